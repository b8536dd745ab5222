"""Monte Carlo campaigns: many perturbed flights of one mission, locally or on Dask.

The door::

    from harness.campaign import load_campaign, run_campaign
    result = run_campaign(load_campaign("campaigns/pitch_hover_30.yaml"), "runs/campaign")
    result.rows      # the results table: one dict per (run, law), parameters and metrics
    result.summary   # pass rates with Wilson intervals, percentiles, worst runs, paired laws

Modules, one job each: :mod:`~harness.campaign.spec` (the YAML spec and its validation),
:mod:`~harness.campaign.parameters` (what can vary and where it lands),
:mod:`~harness.campaign.sampling` (run K's draw and documents), :mod:`~harness.campaign.single_run`
(one run in process, one row),
:mod:`~harness.campaign.execution` (process pool, Dask LocalCluster, a Dask scheduler),
:mod:`~harness.campaign.table` (the CSV and resuming), :mod:`~harness.campaign.summary`,
:mod:`~harness.campaign.figures`, :mod:`~harness.campaign.folder` (all of it into a folder) and
:mod:`~harness.campaign.mavlink_replay` (run K again over MAVLink lockstep SITL).

Runs fly in process (:mod:`harness.inprocess`): the plant, the companion's control step and the
wire's float32 rounding, no sockets, with the metrics of the MAVLink flight. The plant is
perturbed, the controller keeps the mission's nominal model. To vary one more thing, add a
parameter to :data:`harness.campaign.parameters.PARAMETERS`.
"""

from harness.campaign.folder import CampaignError, CampaignResult, run_campaign
from harness.campaign.spec import CampaignSpec, load_campaign

__all__ = ["CampaignError", "CampaignResult", "CampaignSpec", "load_campaign", "run_campaign"]
