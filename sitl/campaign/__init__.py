"""Monte Carlo campaigns: many perturbed flights of one mission, locally or on Dask.

The door::

    from sitl.campaign import load_campaign, run_campaign
    result = run_campaign(load_campaign("campaigns/pitch_hover_30.yaml"), "runs/campaign")
    result.rows      # the results table: one dict per (run, law), parameters and metrics
    result.summary   # pass rates with Wilson intervals, percentiles, worst runs, paired laws

Modules, one job each: :mod:`~sitl.campaign.spec` (the YAML spec and its validation),
:mod:`~sitl.campaign.parameters` (what can vary and where it lands), :mod:`~sitl.campaign.sampling`
(run K's draw and documents), :mod:`~sitl.campaign.run` (one run in process, one row),
:mod:`~sitl.campaign.execution` (process pool, Dask LocalCluster, a Dask scheduler),
:mod:`~sitl.campaign.table` (the CSV and resuming), :mod:`~sitl.campaign.summary`,
:mod:`~sitl.campaign.plots`, :mod:`~sitl.campaign.campaign` (all of it into a folder) and
:mod:`~sitl.campaign.replay` (run K again over MAVLink lockstep SITL).

Runs fly in process (:mod:`sitl.inprocess`): the plant, the companion's control step and the
wire's float32 rounding, no sockets, with the metrics of the MAVLink flight. The plant is
perturbed, the controller keeps the mission's nominal model. To vary one more thing, add a
parameter to :data:`sitl.campaign.parameters.PARAMETERS`.
"""

from sitl.campaign.campaign import CampaignError, CampaignResult, run_campaign
from sitl.campaign.spec import CampaignSpec, load_campaign

__all__ = ["CampaignError", "CampaignResult", "CampaignSpec", "load_campaign", "run_campaign"]
