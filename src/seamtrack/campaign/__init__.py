"""Campaigns: many seeded runs over worlds, controllers, noise, start poses and speeds, and their report.

A spec (TOML, docs/campaigns.md) names the dimensions; :func:`load_spec`
checks it and expands it into runs; :func:`run_campaign` runs what the
campaign's manifest lacks on a local process pool (:class:`LocalPool`) or a
Ray cluster (:class:`RayEngine`, the ``cluster`` extra), appending each
run's line to ``DIR/manifest.jsonl`` as it finishes; :func:`write_report`
turns the manifest into the report (HTML page and JSON table).
"""

from seamtrack.campaign.spec import (
    CampaignSpec,
    SpecError,
    load_spec,
    parse_spec,
    run_key,
)

__all__ = ["CampaignSpec", "SpecError", "load_spec", "parse_spec", "run_key"]
