"""The sizing envelope: every disturbance kind at both mass corners per motor and gear, each at its
worst direction found by a search that refines a 10 deg grid at its local peaks, on dask.distributed.

Direction search (``DirectionSearch``): directions modulo 180 deg (a and a + 180 give the same
magnitudes, ``cases.DIRECTIONS_DEG``); the grid 0, 10, ..., 170, then a branch per local peak of
the grid (the MAX_BRANCHES worst), each refined per stage of ``REFINE_STAGES_DEG`` by the offsets +-o
around its own worst so far, to 1 deg. A peak of the severity lies between the neighbours of its
grid peak, within 10 deg of it; one that is symmetric about its top lies within 5 deg, the points
+-4, +-8 leave it within 2 deg of the best, and +-1, +-2 find it to the nearest degree. Peaks less than
20 deg apart can share one grid peak, and only the worse is then refined. The margins are not
smooth in the direction (their peak over time moves from one moment of the burn to another): the
couple's has two peaks 30 deg apart, which the single refinement of a 30 deg grid before could
not both see (docs/sizing.md "Worst direction per case"). Severity as ``cases.severity``.

Motor and gear pairs (``envelope_group``): the searches of all their cases advance stage by stage,
each stage one ``engines.run_many`` call, so a batched engine integrates them together.
``run_envelope``: the pairs split into one dask task per worker, the catalog (and FMUs) shipped as
in ``sweep``; every wait bounded.
"""

from __future__ import annotations

import os
import secrets
import time
from concurrent.futures import CancelledError
from dataclasses import dataclass, field, replace
from pathlib import Path

from cosim.catalog.load import CATALOG_PATH, ZERO_CELSIUS, Datasheet, completed_motor, load_catalog, load_datasheets
from cosim.catalog.scenarios import CORNERS, DISTURBANCES
from cosim.physics.params import MotorParams, Scenario
from cosim.sizing.assessment import CHECKS, PEAKS, Conditions, assess, failed_result, motor_notes
from cosim.sizing.cases import DIRECTIONS_DEG, SizingCase, SizingRun, case_scenario, check, paper_burn, severity
from cosim.sizing.design import design_gains
from cosim.sizing.drive import sizing_drive
from cosim.sizing.engines import ENGINES, fmu_dir, run_many
from cosim.sizing.policy import load_policy
from cosim.sizing.study import SweepError
from cosim.sizing.sweep import (
    CATALOG_NAME,
    SCHEDULER_TIMEOUT,
    _client,
    _completed,
    _one_line,
    _payload,
    materialized,
    payload,
)

#: [s] default of how long the envelope waits for the next task to finish: one task is the 8 cases of
#: each of its motor and gear pairs, up to 18 + 8 MAX_BRANCHES directions each, whole burns with the drive simulated.
ENVELOPE_TIMEOUT = 3600.0
#: Offsets [deg] tried around each branch's worst direction so far, one tuple per refining stage.
REFINE_STAGES_DEG = ((4.0, 8.0), (1.0, 2.0))
#: Branches refined at most: the most severe local peaks of the grid.
MAX_BRANCHES = 3
HALF_TURN = 180.0   # [deg] the period of the magnitudes in the direction


@dataclass
class DirectionSearch:
    """The worst direction [deg] of one case (modulo 180 deg): ``grid``, then one branch per local
    peak of the grid (a point worse than the one before it and not better than the one after, on the
    circle; the MAX_BRANCHES worst, or the worst point when the grid is flat), each refined per stage
    by the offsets +-o around its own worst so far. ``pending()`` gives the current stage's
    directions not yet recorded ([] when done); ``record`` stores one direction's severity (larger =
    worse)."""

    grid: tuple[float, ...] = DIRECTIONS_DEG
    stages: tuple[tuple[float, ...], ...] = REFINE_STAGES_DEG
    severities: dict[float, tuple] = field(default_factory=dict)
    stage: int = 0
    _open: list[float] | None = None        # the current stage's directions not recorded yet
    _branches: list[list[float]] = field(default_factory=list)   # per branch the directions it holds

    @classmethod
    def for_case(cls, case: SizingCase) -> DirectionSearch:
        """The search of ``case``: its one direction when given, else the refined grid."""
        if case.direction_deg is None:
            return cls()
        return cls(grid=(float(case.direction_deg),), stages=())

    @property
    def worst(self) -> float:
        """The worst direction recorded so far (the first recorded among equals)."""
        return max(self.severities, key=self.severities.get)

    def pending(self) -> list[float]:
        """The current stage's directions not recorded yet; a stage with none new is skipped."""
        while not self._open and self.stage <= len(self.stages):
            if self.stage == 0:
                candidates = list(self.grid)
            else:
                if self.stage == 1:
                    self._branches = [[peak] for peak in self._grid_peaks()]
                candidates = []
                for branch in self._branches:
                    centre = max(branch, key=self.severities.get)
                    proposed = [(centre + sign * offset) % HALF_TURN
                                for offset in self.stages[self.stage - 1] for sign in (-1.0, 1.0)]
                    branch.extend(proposed)
                    candidates.extend(proposed)
            self._open = [d for d in dict.fromkeys(candidates) if d not in self.severities]
            self.stage += 1
        return list(self._open or [])

    def record(self, direction: float, key: tuple) -> None:
        """Store the severity ``key`` of ``direction``."""
        self.pending()
        self.severities[direction] = key
        if direction in self._open:
            self._open.remove(direction)

    def _grid_peaks(self) -> list[float]:
        """The grid's local peaks, the MAX_BRANCHES worst (``DirectionSearch``)."""
        keys = [self.severities[d] for d in self.grid]
        peaks = [d for i, d in enumerate(self.grid) if keys[i] > keys[i - 1] and keys[i] >= keys[(i + 1) % len(keys)]]
        return sorted(peaks, key=self.severities.get, reverse=True)[:MAX_BRANCHES] or [self.worst]


def case_label(result: dict) -> str:
    """'<disturbance>/<corner> at <direction> deg' of a result."""
    return f"{result['disturbance']}/{result['corner']} at {result['direction_deg']:g} deg"


def governing_check(result: dict) -> str | None:
    """The check that limits a result: a run failure or divergence first, then the check with the
    smallest margin (a failing one before a holding one); None when no check ran."""
    for failure in ("error", "divergence"):
        if failure in result["failing"]:
            return failure
    known = {c: m for c, m in result["margins"].items() if m is not None}
    failing = {c: m for c, m in known.items() if c in result["failing"]}
    pool = failing or known
    return min(pool, key=pool.get) if pool else None


def _smallest(result: dict) -> float | None:
    return min((m for m in result["margins"].values() if m is not None), default=None)


@dataclass
class _Pair:
    """One motor (completed from its datasheet) at one gear ratio, with its gain designs per method
    (or the exception a design raised) and the drive of its sizing runs."""

    motor: MotorParams
    sheet: Datasheet
    N_g: float
    designs: dict[str, object]
    drive: object
    filled: list[str]

    def gains(self, method: str):
        design = self.designs[method]
        return design if isinstance(design, Exception) else tuple(design.K)


def _evaluated(todo: list[tuple[_Pair, SizingCase, float]], conditions: Conditions, engine: str,
               fmus: Path | None) -> list[tuple[dict, object]]:
    """Result body and trajectory (None if failed) of each (pair, case, direction), all runs in one
    ``run_many`` (a batched engine integrates them together)."""
    heads, scenarios, bodies = [], [], {}
    for i, (pair, case, direction) in enumerate(todo):
        try:
            gains = pair.gains(case.method)
            if isinstance(gains, Exception):
                raise gains
            scenario = case_scenario(pair.motor, pair.N_g, case, direction, K=gains, drive=pair.drive)
            heads.append({"K": list(gains), "warnings": check(scenario), "burn_time_s": scenario.T_b})
            scenarios.append((i, scenario))
        except Exception as err:  # noqa: BLE001 - every failure of a case is reported, never raised
            heads.append({})
            bodies[i] = (failed_result(f"{type(err).__name__}: {err}"), None)
    for (i, scenario), outcome in zip(scenarios, run_many([s for _, s in scenarios], engine, fmus)):
        try:
            if isinstance(outcome, Exception):
                raise outcome
            bodies[i] = (assess(outcome, scenario, todo[i][0].sheet, conditions), outcome)
        except Exception as err:  # noqa: BLE001 - a failed run or assessment is a fail row
            bodies[i] = (failed_result(f"{type(err).__name__}: {err}"), None)
    return [({**heads[i], **bodies[i][0]}, bodies[i][1]) for i in range(len(todo))]


def _designs(motor: MotorParams, N_g: float, methods) -> dict[str, object]:
    """Per gain design method the design at the ignition mass properties, or the exception it raised."""
    designs = {}
    for method in methods:
        try:
            designs[method] = design_gains(paper_burn().spacecraft, motor, N_g, Scenario().controller.spin, method)
        except Exception as err:  # noqa: BLE001 - the design's failure fails every run with it
            designs[method] = err
    return designs


def envelope(motor: MotorParams, N_g: float, cases: list[SizingCase], sheet: Datasheet | None = None,
             conditions: Conditions | None = None, engine: str = "reference",
             fmus: Path | None = None) -> list[SizingRun]:
    """One SizingRun per case at its worst direction for ``motor`` at gear ratio N_g [-]
    (``envelope_group`` of this one pair)."""
    return envelope_group([(motor, N_g, sheet)], cases, conditions, engine, fmus)[0]


def envelope_group(pairs: list[tuple[MotorParams, float, Datasheet | None]], cases: list[SizingCase],
                   conditions: Conditions | None = None, engine: str = "reference",
                   fmus: Path | None = None) -> list[list[SizingRun]]:
    """Per (motor, gear ratio [-], datasheet) pair one SizingRun per case at its worst direction; per
    pair the worst is marked ``governing``. The searches of every case of every pair advance
    together, one ``run_many`` per stage (a vectorized call over more runs costs little more, so the
    pairs of a task share it); K is designed once per pair at the ignition mass properties; only each
    case's worst trajectory is kept. A failure of any step is a "fail" result naming it, never an
    exception."""
    start = time.perf_counter()
    conditions = conditions or Conditions()
    for case in cases:
        case.validate()
    conditions.validate()
    prepared = []
    for motor, N_g, sheet in pairs:
        sheet = sheet or Datasheet()
        completed, filled = completed_motor(motor, sheet)
        designs = _designs(completed, N_g, dict.fromkeys(case.method for case in cases))
        drive = sizing_drive(completed, sheet, conditions)
        prepared.append(_Pair(completed, sheet, float(N_g), designs, drive, filled))
    jobs = [(pair, case) for pair in prepared for case in cases]
    searches = [DirectionSearch.for_case(case) for _, case in jobs]
    for i, (pair, case) in enumerate(jobs):
        if isinstance(pair.designs[case.method], Exception):     # nothing to refine: every run fails alike
            searches[i] = replace(searches[i], stages=())
    kept: list[tuple[dict, object] | None] = [None] * len(jobs)
    searched: list[dict[float, dict]] = [{} for _ in jobs]
    while todo := [(i, d) for i, search in enumerate(searches) for d in search.pending()]:
        outcomes = _evaluated([(*jobs[i], d) for i, d in todo], conditions, engine, fmus)
        for (i, direction), (body, tr) in zip(todo, outcomes):
            searches[i].record(direction, severity(body))
            searched[i][direction] = body
            if searches[i].worst == direction:
                kept[i] = (body, tr)
    by_pair: dict[int, list[SizingRun]] = {id(pair): [] for pair in prepared}
    for (pair, case), (motor, _, _), search, (body, tr), bodies in zip(
            jobs, [p for p in pairs for _ in cases], searches, kept, searched):
        design = pair.designs[case.method]
        poles = None if isinstance(design, Exception) else design.poles
        winding = body.pop("_winding_temperature", None)
        for other in bodies.values():
            other.pop("_winding_temperature", None)
        result = {
            "motor": motor.name, "mass_kg": motor.mass, "gear_ratio": pair.N_g, "engine": engine,
            "disturbance": case.disturbance, "direction_deg": search.worst, "corner": case.corner,
            "direction_search": [{"direction_deg": d, "verdict": r["verdict"], "smallest_margin": _smallest(r)}
                                 for d, r in bodies.items()],
            "design": {"method": case.method,
                       "poles": None if poles is None else [[float(p.real), float(p.imag)] for p in poles]},
            "conditions": {"current_limit_A": conditions.current_limit,
                           "ambient_C": conditions.T_ambient - ZERO_CELSIUS,
                           "start_C": conditions.T_start - ZERO_CELSIUS,
                           "winding_limit_C": None if conditions.T_winding_max is None
                           else conditions.T_winding_max - ZERO_CELSIUS, "policy": conditions.policy.name},
            **body, "units": {**{q: u for q, (_, u) in PEAKS.items()}, **{f"check {c}": u for c, u in CHECKS.items()}},
            "notes": motor_notes(pair.motor, pair.sheet, pair.filled), "elapsed_s": time.perf_counter() - start}
        result["governing_check"] = governing_check(result)
        by_pair[id(pair)].append(SizingRun(result, tr, winding))
    for runs in by_pair.values():
        governing = max(runs, key=lambda r: severity(r.result))
        for r in runs:
            r.result["governing"] = r is governing
    return [by_pair[id(pair)] for pair in prepared]


def size_one(motor: MotorParams, N_g: float, case: SizingCase | None = None, sheet: Datasheet | None = None,
             conditions: Conditions | None = None, engine: str = "reference", fmus: Path | None = None) -> SizingRun:
    """``envelope`` of one case: ``motor`` at gear ratio N_g [-] in the case's worst direction."""
    return envelope(motor, N_g, [case or SizingCase()], sheet, conditions, engine, fmus)[0]


def envelope_cases(disturbances=DISTURBANCES, corners=CORNERS, direction_deg: float | None = None,
                   burn_time: float | None = None, method: str = "place") -> list[SizingCase]:
    """Every disturbance kind at every mass corner (disturbance-major order)."""
    return [SizingCase(d, direction_deg, c, burn_time, method) for d in disturbances for c in corners]


def row_scenario(row: dict, catalog: str | Path = CATALOG_PATH) -> Scenario:
    """The scenario of a ``--json`` row of ``tvc-cosim size`` (its motor completed from ``catalog``,
    its gains, drive, case and direction), to run it again alone."""
    sheet = load_datasheets(catalog).get(row["motor"], Datasheet())
    motor = completed_motor(load_catalog(catalog)[row["motor"]], sheet)[0]
    case = SizingCase(row["disturbance"], row["direction_deg"], row["corner"], row["burn_time_s"],
                      row["design"]["method"])
    return case_scenario(motor, row["gear_ratio"], case, row["direction_deg"], K=tuple(row["K"]),
                         drive=sizing_drive(motor, sheet, row_conditions(row)))


def row_conditions(row: dict) -> Conditions:
    """The Conditions of a ``--json`` row of ``tvc-cosim size`` (its policy by name: a shipped one)."""
    given = row["conditions"]
    return Conditions(given["current_limit_A"], given["ambient_C"] + ZERO_CELSIUS,
                      None if given["winding_limit_C"] is None else given["winding_limit_C"] + ZERO_CELSIUS,
                      given["start_C"] + ZERO_CELSIUS, load_policy(given["policy"]))


# ------------------------------------------------------------------------------------- on dask

def envelope_shipped(pairs: list[tuple[str, float]], cases: list[SizingCase], conditions: Conditions, engine: str,
                     files: dict[str, bytes]) -> list[list[SizingRun]]:
    """``envelope_group`` of (motor name, gear ratio) ``pairs`` on a worker from shipped ``files``
    (``sweep.payload``): catalog and FMUs written locally first."""
    folder = materialized(files)
    catalog = folder / CATALOG_NAME
    fmus = folder if any(name.endswith(".fmu") for name in files) else None
    motors, sheets = load_catalog(catalog), load_datasheets(catalog)
    return envelope_group([(motors[name], N_g, sheets.get(name)) for name, N_g in pairs], cases, conditions,
                          engine, fmus)


def task_groups(pairs: list[tuple[str, float]], tasks: int) -> list[list[tuple[str, float]]]:
    """``pairs`` in at most ``tasks`` contiguous groups of sizes differing by at most one (a motor's
    gears stay together where they can: runs of one motor share a vectorized batch)."""
    tasks = max(1, min(tasks, len(pairs)))
    size, extra = divmod(len(pairs), tasks)
    groups, first = [], 0
    for k in range(tasks):
        last = first + size + (k < extra)
        groups.append(pairs[first:last])
        first = last
    return groups


def _label(group: list[tuple[str, float]]) -> str:
    return ", ".join(f"{name} N_g = {N_g:g}" for name, N_g in group)


@dataclass
class EnvelopeOutcome:
    """The runs finished (by motor, gear, then case) and, when the envelope stopped part-way, why."""

    runs: list[SizingRun]
    error: str | None = None


def run_envelope(motors: list[str], gears: list[float], cases: list[SizingCase], conditions: Conditions,
                 engine: str = "reference", catalog: str | Path = CATALOG_PATH, scheduler: str | None = None,
                 workers: int | None = None, timeout: float = ENVELOPE_TIMEOUT, progress=None) -> EnvelopeOutcome:
    """``envelope`` of every motor (catalog names) and gear ratio [-] on the scheduler at ``scheduler``
    or a local cluster of ``workers`` processes (default: the cores) with one thread each, the pairs
    in one dask task per worker (``task_groups``; each task's runs share its vectorized batches); the
    catalog (and for the cosim engine the FMUs) shipped as the sweep does.

    Bad input (workers, scheduler address, an unreachable scheduler) raises SweepError before any work.
    A task that raises (e.g. its worker was lost) is named in ``error`` and the others go on; no task
    finishing for ``timeout`` [s], a cancelled task or an interrupt stops the envelope. ``progress``, if
    given, is called with each finished motor and gear's list of SizingRuns.
    """
    if engine not in ENGINES:
        raise SweepError(f"engine {engine!r} is not one of {', '.join(ENGINES)}")
    if not timeout > 0:
        raise SweepError(f"timeout (--timeout) = {timeout} s must be > 0")
    fmus = fmu_dir() if engine == "cosim" else None
    client, cluster = _client(scheduler, (os.cpu_count() or 1) if workers is None else workers)
    where, token = client.scheduler.address, secrets.token_hex(4)
    done: dict[tuple[str, float], list[SizingRun]] = {}
    problems: list[str] = []
    try:
        shipped = client.submit(_payload, payload(catalog, fmus), key=f"tvc-envelope-payload-{token}", pure=False)
        pairs = [(name, float(N_g)) for name in motors for N_g in gears]
        addresses = sorted(client.scheduler_info()["workers"])
        # each task asks for a worker of its own: left to itself the scheduler runs them all where the
        # payload is, one after the other (it cannot know they are long)
        def placement(k: int) -> dict:
            return {"workers": addresses[k % len(addresses)], "allow_other_workers": True} if addresses else {}

        futures = {client.submit(envelope_shipped, group, cases, conditions, engine, shipped,
                                 key=f"tvc-envelope-{k}-{token}", pure=False, **placement(k)): group
                   for k, group in enumerate(task_groups(pairs, len(addresses)))}
        for future in _completed(futures, timeout):
            group = futures[future]
            try:
                finished = future.result()
            except CancelledError as err:
                problems.append(f"the cluster cancelled {_label(group)} ({err}); check the scheduler {where} "
                                "and its workers")
                break
            except Exception as err:  # noqa: BLE001 - e.g. the task killed its worker: named, the others go on
                problems.append(f"{_label(group)} lost ({type(err).__name__}: {_one_line(err)})")
                continue
            for pair, runs in zip(group, finished):
                done[pair] = runs
                if progress:
                    progress(runs)
    except TimeoutError:
        problems.append(f"no motor and gear finished within {timeout:g} s; check that the scheduler {where} "
                        f"answers, that its workers are alive, and the load (here {os.getloadavg()[0]:.1f}); "
                        "raise the wait with --timeout")
    except KeyboardInterrupt:
        problems.append("interrupted")
    finally:
        client.close(timeout=SCHEDULER_TIMEOUT)
        if cluster is not None:
            cluster.close(timeout=SCHEDULER_TIMEOUT)
    runs = [r for name in motors for N_g in gears for r in done.get((name, float(N_g)), [])]
    error = None
    if problems:
        error = (f"{'; '.join(problems)}; {len(done)} of {len(motors) * len(gears)} motor and gear pairs finished "
                 "(kept in the output)")
    return EnvelopeOutcome(runs, error)
