"""A whole campaign into its folder: resume, execute, table, summary, plots.

The folder holds ``campaign.json`` (the spec's fingerprint and what it varied), ``results.csv``
(:mod:`harness.campaign.table`), ``summary.json`` (:mod:`harness.campaign.summary`) and the PNGs
(:mod:`harness.campaign.figures`). Started again on the same folder, a campaign skips the runs
already in ``results.csv``; a folder of another campaign is refused unless ``restart``.

The trim columns (:mod:`harness.campaign.single_run`) are no flight result: rows read without them,
or written under other margins than :data:`TRIM_CHECK` (``campaign.json`` records them), get them
recomputed from their draws, and ``results.csv`` is written again with them.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from autopilot.analysis.results import json_safe
from autopilot.mission.feasibility import SAMPLE_STEP_S, THRUST_SHARE, TILT_MARGIN_DEG
from autopilot.mission.schema import mission_from_dict
from harness.campaign import figures
from harness.campaign.adaptation import has_estimate_and_bound
from harness.campaign.execution import execute
from harness.campaign.single_run import columns, draw_trim
from harness.campaign.spec import CampaignSpec
from harness.campaign.summary import LIMITED, influence, summarize
from harness.campaign.table import TableWriter, read_table, rewrite_table, table_columns

Progress = Callable[[int, int, int, float], None]  # (done, total, failed, elapsed s)
# what the trim columns were computed with (autopilot.mission.feasibility)
TRIM_CHECK = {"tilt_margin_deg": TILT_MARGIN_DEG, "thrust_share": THRUST_SHARE,
              "sample_step_s": SAMPLE_STEP_S, "reference": "pose, velocity and acceleration"}


class CampaignError(RuntimeError):
    """The campaign folder belongs to another campaign."""


@dataclass
class CampaignResult:
    """What a campaign produced."""

    rows: list[dict[str, Any]]  # the results table, sorted by (index, law)
    summary: dict[str, Any]
    folder: Path
    plots: list[Path]
    flown: int  # runs flown by this call (the rest came from the results file)
    wall_time_s: float  # s


def run_campaign(spec: CampaignSpec, folder: str | Path, *, workers: int | None = None,
                 executor: str = "process", scheduler: str | None = None,
                 progress: Progress | None = None, restart: bool = False,
                 make_plots: bool = True) -> CampaignResult:
    """Fly every (run, law) of ``spec`` not yet in ``folder``'s results; summarise and plot.

    Parameters
    ----------
    spec : CampaignSpec
    folder : str or Path
        The campaign folder (created).
    workers, executor, scheduler
        Where the runs execute (:func:`harness.campaign.execution.execute`).
    progress : callable, optional
        ``progress(done, total, failed, elapsed_s)`` after every run.
    restart : bool
        Discard the folder's results (also those of another campaign).
    make_plots : bool
        Write the PNGs.

    Raises
    ------
    CampaignError
        ``folder`` holds the results of another campaign and ``restart`` is False.
    """
    wall0 = time.perf_counter()
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    table, meta = folder / "results.csv", folder / "campaign.json"
    fingerprint = spec.fingerprint()
    old_meta = json.loads(meta.read_text()) if meta.exists() else {}
    if restart:
        table.unlink(missing_ok=True)
    elif meta.exists() and table.exists():
        old = old_meta.get("fingerprint")
        if old != fingerprint:
            raise CampaignError(f"{folder} holds another campaign ({old}, this one is "
                                f"{fingerprint}): use another folder or restart")
    cols = columns(spec)
    stored, recomputed = _with_trim(spec, read_table(table),
                                    old_meta.get("trim_check") == TRIM_CHECK)
    if recomputed or (stored and table_columns(table) != cols):
        rewrite_table(table, stored, cols)
    # after the table: campaign.json's trim_check vouches for the trim columns written
    meta.write_text(_dump({"name": spec.name, "spec": spec.source,
                           "mission": spec.mission_source, "fingerprint": fingerprint,
                           "runs": spec.runs, "seed": spec.seed, "laws": spec.law_names,
                           "parameters": {d.name: {d.kind: list(d.args)}
                                          for d in spec.parameters},
                           "trim_check": TRIM_CHECK}))
    rows = [r for r in stored if r["index"] < spec.runs]
    done = {(r["index"], r["law"]) for r in rows}
    tasks = [(i, law) for i in range(spec.runs) for law in spec.law_names
             if (i, law) not in done]
    failed = sum(not r["passed"] for r in rows)
    total, flown = spec.runs * len(spec.laws), 0
    writer = TableWriter(table, cols)
    try:
        for row in execute(spec, tasks, workers=workers, executor=executor,
                           scheduler=scheduler):
            writer.write(row)
            rows.append(row)
            flown += 1
            failed += not row["passed"]
            if progress is not None:
                progress(len(rows), total, failed, time.perf_counter() - wall0)
    finally:
        writer.close()
    rows.sort(key=lambda r: (r["index"], spec.law_names.index(r["law"])))
    acc = mission_from_dict(spec.mission_data, spec.mission_source).acceptance
    limits = {k: getattr(acc, k) for k in LIMITED}
    summary = {"name": spec.name, "spec": spec.source, "mission": spec.mission_source,
               "runs": spec.runs, "seed": spec.seed, "varied": spec.varied,
               **summarize(rows, spec.law_names, spec.varied, limits)}
    (folder / "summary.json").write_text(_dump(summary))
    pngs = _plots(spec, rows, folder, limits) if make_plots and rows else []
    return CampaignResult(rows, summary, folder, pngs, flown, time.perf_counter() - wall0)


def _with_trim(spec: CampaignSpec, rows: list[dict[str, Any]], current: bool,
               ) -> tuple[list[dict[str, Any]], bool]:
    """``rows`` with their trim columns, kept where ``current`` (computed with
    :data:`TRIM_CHECK`) and present, recomputed from the draw (once per index) otherwise; and
    whether any was recomputed."""
    cache: dict[int, dict[str, Any]] = {}
    out = []
    for r in rows:
        if not (current and "trim_feasible" in r):
            if r["index"] not in cache:
                cache[r["index"]] = draw_trim(spec, r["index"])
            r = {**r, **cache[r["index"]]}
        out.append(r)
    return out, bool(cache)


def _plots(spec: CampaignSpec, rows: list[dict[str, Any]], folder: Path,
           limits: dict[str, float]) -> list[Path]:
    laws = spec.law_names
    out = [figures.error_cdf(rows, laws, (limits["rms_position_m"], limits["rms_attitude_deg"]),
                           folder / "error_cdf.png")]
    if spec.varied:
        out.append(figures.pass_rate(rows, laws, spec.varied, folder / "pass_rate.png"))
    first = [r for r in rows if r["law"] == laws[0]]
    ranked = list(influence(first, spec.varied))
    if len(ranked) >= 2:
        out.append(figures.scatter(rows, laws[0], (ranked[0], ranked[1]), folder / "scatter.png"))
    adapted = [law for law in laws if any(r["law"] == law and has_estimate_and_bound(r)
                                          for r in rows)]
    if adapted:
        factor = spec.mission_data.get("controller", {}).get("adaptive", {}).get(
            "leakage_factor")
        out.append(figures.estimate_vs_bound(rows, adapted, factor,
                                           folder / "estimate_vs_bound.png"))
    return out


def _dump(data: dict[str, Any]) -> str:
    return json.dumps(json_safe(data), indent=2) + "\n"
