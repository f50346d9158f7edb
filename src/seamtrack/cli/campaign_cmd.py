"""`seamtrack campaign`: many seeded runs from a spec, on a process pool or a Ray cluster, and their report."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import click

from seamtrack.cli.common import CliError


@click.command("campaign")
@click.argument("spec_path", metavar="SPEC.toml", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--workers",
    type=click.IntRange(min=1),
    default=None,
    help="Worker processes (default: one per core; with --ray local, the CPUs of the local instance).",
)
@click.option(
    "--ray",
    "ray_address",
    default=None,
    metavar="ADDRESS|auto|local",
    help="Run on Ray: a cluster's address, auto (the running cluster) or local (an instance started "
    'here). Needs the cluster extra: pip install -e ".[cluster]".',
)
@click.option(
    "--out",
    "out_dir",
    default=None,
    type=click.Path(file_okay=False, path_type=Path),
    help="The campaign's folder: manifest.jsonl, report.html, report.json (default campaigns/NAME).",
)
@click.option("--resume", is_flag=True, help="Run only what the folder's manifest lacks, then report.")
@click.option("--json", "as_json", is_flag=True, help="Print the outcome as one JSON object.")
def campaign_command(spec_path, workers, ray_address, out_dir, resume, as_json) -> None:
    """Run a campaign: every run its spec stands for, each appended to DIR/manifest.jsonl as it finishes."""
    from seamtrack.campaign.engines import EngineError, LocalPool, RayEngine
    from seamtrack.campaign.report import write_report
    from seamtrack.campaign.runner import CampaignError, run_campaign
    from seamtrack.campaign.spec import SpecError, load_spec

    try:
        spec = load_spec(spec_path)
    except SpecError as exc:
        raise CliError(str(exc)) from None
    out_dir = out_dir if out_dir is not None else Path("campaigns") / spec.name

    def engine():
        if ray_address is not None:
            return RayEngine(ray_address, workers)
        return LocalPool(workers)

    def progress(line, finished, todo):
        if as_json:
            return
        p = line["params"]
        what = ", ".join(f"{k}={v}" for k, v in p.items() if k not in ("max_time_s", "max_images"))
        if "error" in line:
            state = f"ERROR {line['error'][:80]}"
        else:
            s = line["summary"]
            state = f"{s['ended']} in {line['wall_s']:.1f} s"
        click.echo(f"[{finished}/{todo}] {what}: {state}", err=True)

    try:
        status = run_campaign(spec, out_dir, engine, resume=resume, on_line=progress)
    except (SpecError, CampaignError, EngineError) as exc:
        raise CliError(str(exc)) from None
    except OSError as exc:
        raise CliError(f"{out_dir}: {exc}") from None
    finally:
        if isinstance(sys.exc_info()[1], KeyboardInterrupt):  # the engine is stopped; the entry point exits 130
            click.echo(
                f"stopped: the runs finished so far are in {out_dir / 'manifest.jsonl'} "
                "(--resume goes on with the rest)",
                err=True,
            )
    report = write_report(spec, out_dir)
    out = {
        "campaign": spec.name,
        "out": str(out_dir),
        "runs": status.total,
        "done_before": status.done_before,
        "ran": status.ran,
        "errors": status.errors,
        "wall_s": round(status.wall_s, 2),
        "engine": status.engine,
        "success_rate": report["overall"]["success_rate"],
        "report": str(out_dir / "report.html"),
        "table": str(out_dir / "report.json"),
    }
    if as_json:
        click.echo(json.dumps(out))
    else:
        rate = out["success_rate"]
        click.echo(
            f"campaign {spec.name}: {status.total} runs ({status.done_before} done before, {status.ran} now"
            f"{f', {status.errors} in error' if status.errors else ''}); success "
            f"{'n/a' if rate is None else f'{100 * rate:.1f} %'}; report {out['report']}"
        )
