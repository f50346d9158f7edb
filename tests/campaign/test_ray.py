"""The same campaign on a local Ray instance and on the local process pool: the same results, run for run.

Needs the cluster extra (``pip install -e ".[cluster]"``, which .ci/run installs); without Ray
the test is skipped, saying so.
"""

from __future__ import annotations

import pytest

from seamtrack.campaign.engines import LocalPool, RayEngine
from seamtrack.campaign.manifest import read_manifest
from seamtrack.campaign.runner import run_campaign
from seamtrack.campaign.spec import load_spec, run_key

ray = pytest.importorskip("ray", reason='Ray is the cluster extra: pip install -e ".[cluster]"')


@pytest.fixture
def local_ray():
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    try:
        yield
    finally:
        ray.shutdown()


def test_ray_gives_the_local_pools_results(small_spec, tmp_path, local_ray, result_of):
    spec = load_spec(small_spec)
    on_ray = run_campaign(spec, tmp_path / "ray", lambda: RayEngine(None))
    on_pool = run_campaign(spec, tmp_path / "pool", lambda: LocalPool(2))
    assert on_ray.engine["engine"] == "ray" and on_ray.engine["workers"] == 2
    assert on_ray.ran == on_pool.ran == len(spec.runs())
    a = sorted(map(result_of, read_manifest(tmp_path / "ray" / "manifest.jsonl")), key=lambda r: r["key"])
    b = sorted(map(result_of, read_manifest(tmp_path / "pool" / "manifest.jsonl")), key=lambda r: r["key"])
    assert [r["key"] for r in a] == sorted(run_key(p) for p in spec.runs())
    assert all("error" not in r for r in a)
    assert a == b
