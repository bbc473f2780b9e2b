"""Campaigns: many runs of one system over parameter grids, random draws and seeds, in
parallel on Dask (``auvtrack sweep``; docs/campaigns.md).

``campaign`` reads the TOML file, ``runner`` drives Dask, ``worker`` is what runs in a
worker process (one reused ``master.session.Session``), ``metrics`` measures a run,
``store`` keeps the journal and the tables, ``figures`` draws the plots, ``scratch`` is the
sweep's temporary folder.
"""
from auvtrack.sweep.campaign import Campaign, CampaignError, RunSpec, load_campaign
from auvtrack.sweep.runner import SweepResult, run_campaign

__all__ = ["Campaign", "CampaignError", "RunSpec", "load_campaign", "run_campaign", "SweepResult"]
