"""`seamtrack study`: a crossed gage R&R study of gap and flush from a spec (docs/study.md)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from seamtrack.cli.common import CliError


@click.command("study")
@click.argument("spec_path", metavar="SPEC.toml", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    help="Worker processes (each runs one trial at a time).",
)
@click.option(
    "--ray",
    "ray_address",
    default=None,
    metavar="ADDRESS|auto|local",
    help="Run the trials on Ray (as seamtrack campaign does).",
)
@click.option(
    "--out",
    "out_dir",
    default=None,
    type=click.Path(file_okay=False, path_type=Path),
    help="The study's folder: heads/, trials.jsonl, study.json (default studies/NAME).",
)
@click.option(
    "--report",
    "report_path",
    default=None,
    type=click.Path(dir_okay=False, path_type=Path),
    help="Write the study report (one self-contained HTML page) here.",
)
@click.option("--resume", is_flag=True, help="Run only the trials the folder's trials.jsonl lacks, then analyse.")
@click.option("--json", "as_json", is_flag=True, help="Print the study's figures as one JSON object.")
def study_command(spec_path, workers, ray_address, out_dir, report_path, resume, as_json) -> None:
    """Run a gauge study: every operator measures every station in every trial; gage R&R by ANOVA.

    Exit status: 0 done, 2 bad spec (nothing run), 4 the study could not be completed
    (a run failed, or a station was not read in some run)."""
    from seamtrack.campaign.engines import EngineError, LocalPool, RayEngine
    from seamtrack.study.runner import StudyError, run_study, study_json
    from seamtrack.study.spec import StudySpecError, load_study_spec

    try:
        spec = load_study_spec(spec_path)
    except StudySpecError as exc:
        raise CliError(str(exc)) from None
    out_dir = out_dir if out_dir is not None else Path("studies") / spec.name
    if not resume and (out_dir / "trials.jsonl").exists():
        raise CliError(f"{out_dir} already holds a study's runs: --resume to go on with them, or --out another folder")
    if report_path is not None and report_path.parent and not report_path.parent.exists():
        raise CliError(f"--report: the folder {report_path.parent} does not exist")

    def engine():
        return RayEngine(ray_address, workers) if ray_address is not None else LocalPool(workers)

    def progress(line, finished, todo):
        if as_json:
            return
        p = line["params"]
        state = (
            f"ERROR {line['error'][:80]}"
            if "error" in line
            else f"{line['summary']['ended']}, {sum(s['kind'] != 'none' for s in line['stations'])} of "
            f"{len(line['stations'])} stations read, in {line['wall_s']:.0f} s"
        )
        click.echo(f"[{finished}/{todo}] {p['operator_name']}, trial {p['trial'] + 1}: {state}", err=True)

    try:
        result = run_study(spec, out_dir, engine, resume=resume, on_line=progress)
    except EngineError as exc:
        raise CliError(str(exc)) from None
    except StudyError as exc:
        click.echo(f"Error: {exc} (the runs are in {out_dir / 'trials.jsonl'})", err=True)
        sys.exit(4)
    except OSError as exc:
        raise CliError(f"{out_dir}: {exc}") from None
    out = study_json(result)
    if report_path is not None:
        from seamtrack.study.report import write_study_report

        write_study_report(result, report_path)
        out["study"]["report"] = str(report_path)
    if as_json:
        click.echo(json.dumps(out))
        return
    for q in ("gap", "flush"):
        d = out[q]
        click.echo(
            f"{q}: %GRR {d['grr_percent_tolerance']:.1f} % of the tolerance, {d['grr_percent_tv']:.1f} % of TV, "
            f"ndc {d['ndc']} ({d['rating']}); EV {d['ev_mm']:.4f} AV {d['av_mm']:.4f} PV {d['pv_mm']:.4f} mm"
        )
    r = out["refind"]
    click.echo(
        f"stations found again within {r['max_abs_mm']:.1f} mm (sd {r['sd_mm']:.2f} mm) of where they are; "
        f"{out['study']['runs']} runs in {out['study']['wall_s']:.0f} s; {out_dir / 'study.json'}"
    )
