"""The envelope: the direction search alone (synthetic severities, no physics), then one motor and
gear through ``envelope`` with the reference engine on a short burn."""

import math

import pytest

from cosim.catalog.load import load_datasheets, load_motor
from cosim.catalog.scenarios import CORNERS, DISTURBANCES
from cosim.sizing import envelope as envelope_module
from cosim.sizing.cases import DIRECTIONS_DEG, SizingCase, severity
from cosim.sizing.envelope import MAX_BRANCHES, DirectionSearch, envelope, envelope_cases, governing_check

PAPER = load_motor("FAULHABER_3890_CR")
SHEET = load_datasheets()["FAULHABER_3890_CR"]


def searched(search: DirectionSearch, key) -> list[list[float]]:
    """Drive ``search`` with the severity function ``key``; the directions of each stage."""
    stages = []
    while pending := search.pending():
        stages.append(pending)
        for direction in pending:
            search.record(direction, key(direction))
    return stages


def smooth(peak_deg: float):
    """A severity with one maximum per 180 deg at ``peak_deg``: the smallest margin 1 - cos^2(a - peak)."""
    return lambda a: (False, math.cos(math.radians(a - peak_deg)) ** 2)


@pytest.mark.parametrize("peak", [0.0, 1.0, 14.0, 15.0, 44.0, 73.0, 90.0, 91.0, 135.0, 164.0, 178.0, 179.0])
def test_the_search_finds_a_known_worst_direction_to_1_deg(peak):
    search = DirectionSearch()
    stages = searched(search, smooth(peak))
    assert search.worst == peak
    assert stages[0] == list(DIRECTIONS_DEG) and len(stages) == 3
    assert all(0.0 <= d < 180.0 and d == round(d) for d in search.severities)
    assert len(search.severities) == sum(map(len, stages)) <= 18 + 8      # one branch; no direction twice


def test_the_search_finds_a_worst_between_whole_degrees_to_the_nearest_degree():
    search = DirectionSearch()
    searched(search, smooth(57.4))
    assert search.worst == 57.0


def bump(centre_deg: float, width_deg: float, height: float):
    """A severity peak of ``height`` at ``centre_deg`` (modulo 180 deg), ``width_deg`` wide."""
    def key(a):
        distance = (a - centre_deg + 90.0) % 180.0 - 90.0
        return height * math.exp(-(distance / width_deg) ** 2)
    return key


def test_the_worse_of_two_peaks_30_deg_apart_is_found_where_the_grid_sees_the_other():
    """The couple's margin measured: a narrow peak at 84 deg worse than a broad one at 114 deg, whose
    grid point (110) is the grid's worst. Refining only around the grid's worst would end at 114."""
    narrow, broad = bump(84.0, 6.0, 1.0), bump(114.0, 20.0, 0.97)
    search = DirectionSearch()
    searched(search, lambda a: (False, max(narrow(a), broad(a))))
    assert max(DIRECTIONS_DEG, key=search.severities.get) == 110.0
    assert search.worst == 84.0 and 114.0 in search.severities


def test_at_most_max_branches_peaks_are_refined():
    """Five equal peaks per half turn (every 36 deg): the grid has five local peaks, MAX_BRANCHES are refined."""
    stages = searched(DirectionSearch(), lambda a: (False, math.cos(math.radians(5.0 * (a - 3.0))) ** 2))
    assert len(stages[1]) == 4 * MAX_BRANCHES and len(stages[2]) <= 4 * MAX_BRANCHES


def test_a_flat_grid_is_refined_around_its_first_point():
    """Every grid direction fails alike (no local peak): one branch, around the first."""
    stages = searched(DirectionSearch(), lambda a: (True, 1.0))
    assert stages[1] == [176.0, 4.0, 172.0, 8.0]


def test_a_failing_direction_is_worse_than_any_margin():
    """Failing first: a narrow band 100-104 deg fails (with a large margin); elsewhere the margins
    peak at 20 deg (smallest margin there). The search must end in the failing band, once it sees it."""
    def key(a):
        return (100.0 <= a <= 104.0, math.cos(math.radians(a - 20.0)) ** 2)
    search = DirectionSearch(grid=(0.0, 30.0, 60.0, 90.0, 102.0, 150.0))
    searched(search, key)
    assert 100.0 <= search.worst <= 104.0


def test_a_given_direction_is_the_only_one_evaluated():
    search = DirectionSearch.for_case(SizingCase(direction_deg=237.5))
    assert searched(search, smooth(10.0)) == [[237.5]] and search.worst == 237.5


def test_governing_check_prefers_failures_then_the_smallest_margin():
    margins = {"stall_torque": 0.3, "voltage_line": 0.1, "rms_current": -0.5, "winding_temperature": None}
    assert governing_check({"failing": ["rms_current"], "margins": margins}) == "rms_current"
    assert governing_check({"failing": [], "margins": {**margins, "rms_current": 0.2}}) == "voltage_line"
    assert governing_check({"failing": ["rms_current", "divergence"], "margins": margins}) == "divergence"
    assert governing_check({"failing": ["error"], "margins": dict.fromkeys(margins)}) == "error"


def test_envelope_cases_are_every_disturbance_at_both_corners():
    cases = envelope_cases(burn_time=2.0)
    assert [(c.disturbance, c.corner) for c in cases] == [(d, c) for d in DISTURBANCES for c in CORNERS]
    assert len(cases) == 8 and all(c.burn_time == 2.0 and c.direction_deg is None for c in cases)


def test_one_run_many_per_stage_for_all_cases_and_the_worst_kept(monkeypatch):
    """Two cases of the paper's motor at N_g = 10 on a 1 s burn: three stages, each ONE run_many call
    holding both cases' directions; each case's direction is the worst of those it evaluated."""
    calls = []
    real = envelope_module.run_many

    def counted(scenarios, engine, fmus):
        calls.append(len(scenarios))
        return real(scenarios, engine, fmus)

    monkeypatch.setattr(envelope_module, "run_many", counted)
    cases = [SizingCase("couple", corner="ignition", burn_time=1.0),
             SizingCase("thrust-point", corner="burnout", burn_time=1.0)]
    runs = envelope(PAPER, 10.0, cases, SHEET)
    assert len(calls) == 3 and calls[0] == 2 * len(DIRECTIONS_DEG) and sum(calls) <= 2 * (18 + 8 * MAX_BRANCHES)
    assert sum(len(r.result["direction_search"]) for r in runs) == sum(calls)
    for run, case in zip(runs, cases):
        r = run.result
        assert (r["disturbance"], r["corner"]) == (case.disturbance, case.corner)
        by_direction = {s["direction_deg"]: s for s in r["direction_search"]}
        assert set(DIRECTIONS_DEG) <= set(by_direction) and r["direction_deg"] in by_direction
        smallest = min(m for m in r["margins"].values() if m is not None)
        assert smallest == by_direction[r["direction_deg"]]["smallest_margin"]
        worse = [s for s in r["direction_search"] if (s["verdict"] == "fail") > (r["verdict"] == "fail")]
        assert not worse
        if r["verdict"] != "fail":
            assert smallest == min(s["smallest_margin"] for s in r["direction_search"])
        assert run.trajectory is not None and run.trajectory.t[-1] == pytest.approx(1.0)
        assert r["governing_check"] in r["margins"]
    assert [r.result["governing"] for r in runs].count(True) == 1
    governing = next(r.result for r in runs if r.result["governing"])
    assert severity(governing) == max(severity(r.result) for r in runs)


def test_a_design_that_fails_gives_fail_rows_not_an_exception():
    """N_g = 0: no control authority (B = 0), the design raises; every case is a fail row naming it."""
    runs = envelope(PAPER, 0.0, envelope_cases(burn_time=1.0), SHEET)
    assert len(runs) == 8
    for run in runs:
        r = run.result
        assert r["verdict"] == "fail" and r["failing"] == ["error"] and r["governing_check"] == "error"
        assert any("UncontrollableError" in reason for reason in r["reasons"]) and run.trajectory is None
        assert len(r["direction_search"]) == len(DIRECTIONS_DEG)


def test_row_scenario_runs_a_json_row_again_to_the_same_figures():
    """A --json row (JSON-safe, through json) rebuilt by row_scenario: the same drive, gains and case,
    so the engine of the envelope (``run_many``, one run as there) gives the row's Table 3 again, bit for bit."""
    import json

    from cosim.cli.common import json_safe
    from cosim.sizing.assessment import Conditions
    from cosim.sizing.engines import run_many
    from cosim.sizing.envelope import row_scenario

    conditions = Conditions(current_limit=25.0, T_start=330.0)
    (run_,) = envelope(PAPER, 20.0, [SizingCase("thrust-angle", 37.0, "burnout", 1.0)], SHEET, conditions)
    row = json.loads(json.dumps(json_safe(run_.result)))
    scenario = row_scenario(row)
    assert scenario.drive.current_limit == 25.0 and scenario.drive.T_start == pytest.approx(330.0)
    assert run_many([scenario])[0].table3() == row["table3"]


def test_task_groups_split_the_pairs_contiguously_and_evenly():
    from cosim.sizing.envelope import task_groups

    pairs = [(m, g) for m in ("A", "B", "C") for g in (5.0, 10.0, 20.0)]
    groups = task_groups(pairs, 2)
    assert [len(g) for g in groups] == [5, 4] and [p for g in groups for p in g] == pairs
    assert task_groups(pairs, 20) == [[p] for p in pairs]      # never an empty task
    assert task_groups(pairs[:1], 0) == [pairs[:1]]


def test_pairs_of_one_group_share_each_stage_and_give_the_rows_of_their_own_envelopes(monkeypatch):
    """Two gears of the paper motor in one group: one run_many per stage for both, and the same rows
    (worst direction, verdict, Table 3) as each pair's own envelope."""
    from cosim.sizing.envelope import envelope_group

    cases = [SizingCase("couple", corner="burnout", burn_time=1.0)]
    alone = [envelope(PAPER, g, cases, SHEET)[0].result for g in (10.0, 20.0)]
    calls = []
    real = envelope_module.run_many

    def counted(scenarios, engine="reference", fmus=None):
        calls.append(len(scenarios))
        return real(scenarios, engine, fmus)

    monkeypatch.setattr(envelope_module, "run_many", counted)
    grouped = [runs[0].result for runs in envelope_group([(PAPER, 10.0, SHEET), (PAPER, 20.0, SHEET)], cases)]
    assert len(calls) == 3 and calls[0] == 2 * len(DIRECTIONS_DEG)
    for mine, theirs in zip(grouped, alone):
        assert (mine["gear_ratio"], mine["direction_deg"], mine["verdict"]) == \
            (theirs["gear_ratio"], theirs["direction_deg"], theirs["verdict"])
        assert mine["table3"] == pytest.approx(theirs["table3"], rel=1e-5)
