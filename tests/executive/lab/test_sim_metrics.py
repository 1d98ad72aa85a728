"""Tests of the sweep metrics: bootstrap intervals over scenes and failure causes."""

from __future__ import annotations

import dataclasses

import pytest

from toolsmith.executive.failures import failure_cause
from toolsmith.executive.lab.sim_metrics import (
    attempt_cause,
    attempt_kind,
    bootstrap_mean,
    config_metrics,
    execution_failures,
    physical_failures,
    recoveries,
    scene_of,
    truth_lost_to_execution,
)
from toolsmith.planner.case_record import CaseAttempt, CaseRecord, SimAttempt, SimCase
from toolsmith.planner.construction import Outcome


def attempt(outcome: Outcome, reason: str) -> CaseAttempt:
    """One simulated attempt."""
    return CaseAttempt("coin", "tongs", True, 0.5, 3, 0.0, SimAttempt(outcome, reason, 1.0))


def case(name: str, config: str, failures: list[str], success: bool = True) -> CaseRecord:
    """A case whose failed attempts have the given reasons (then a success when ``success``)."""
    joins = ("no magnet", "collides", "jaws")
    attempts = [attempt(Outcome.ATTACH_FAILED if any(j in r for j in joins)
                        else Outcome.USE_FAILED, r) for r in failures]  # fmt: skip
    if success:
        attempts.append(attempt(Outcome.SUCCESS, "nail_depth_mm 6"))
    return CaseRecord(tool="hit", domain="woodworking", case=name, config=config,
                      success=success, trusted_success=success, failed_attempts=len(failures),
                      status="success" if success else "budget", nodes_expanded=3,
                      plan_length=2, search_seconds=0.0, attempts=tuple(attempts))  # fmt: skip


def test_causes_split_checks_from_the_arm_the_grasp_and_the_use() -> None:
    assert failure_cause(Outcome.ATTACH_FAILED, "no magnet on coin", 5.0) == "precheck"
    assert (
        failure_cause(Outcome.ATTACH_FAILED, "grasping x: arm collides at (1, 2, 3) m", 2.0)
        == "reach"
    )
    assert failure_cause(Outcome.ATTACH_FAILED, "no grip on bowl: fingers feel 0 0", 2.0) == "grasp"
    assert failure_cause(Outcome.ATTACH_FAILED, "anything", 0.0) == "precheck"
    # Planned before any physics step, but the arm's doing: not a rule check.
    assert (
        failure_cause(Outcome.ATTACH_FAILED, "cannot reach tongs: no collision-free path", 0.0)
        == "reach"
    )
    assert (
        failure_cause(Outcome.ATTACH_FAILED, "part does not fit the jaws (thickness 9 mm)", 0.0)
        == "precheck"
    )
    assert (
        failure_cause(Outcome.USE_FAILED, "came apart: grasp join of coin loaded", 3.0) == "grasp"
    )
    assert failure_cause(Outcome.USE_FAILED, "nail_depth_mm 2.5 (needs >= 5)", 3.0) == "use_short"
    assert failure_cause(Outcome.SUCCESS, "", 3.0) is None
    # A bench attempt tells a rule check (what the robot is given) from the jaw-fit check,
    # which reads the part's true size and so counts as physical.
    assert attempt_cause(attempt(Outcome.ATTACH_FAILED, "no magnet on coin")) == "rule"
    assert attempt_cause(attempt(Outcome.ATTACH_FAILED, "coin has no jaws")) == "rule"
    fit = attempt(Outcome.ATTACH_FAILED, "part does not fit the jaws (thickness 40.0 mm)")
    assert attempt_cause(fit) == "jaw_fit"


def test_the_bootstrap_resamples_scenes_not_cases() -> None:
    same = bootstrap_mean({"a": [2.0, 2.0], "b": [2.0]})
    assert (same.mean, same.low, same.high) == (2.0, 2.0, 2.0)
    spread = bootstrap_mean({"a": [0.0, 0.0, 0.0], "b": [10.0, 10.0, 10.0]})
    assert spread.mean == 5.0 and spread.low == 0.0 and spread.high == 10.0
    assert bootstrap_mean({"a": [1.0], "b": [3.0]}) == bootstrap_mean({"a": [1.0], "b": [3.0]})
    with pytest.raises(ValueError, match="no values"):
        bootstrap_mean({})


def test_config_metrics_count_physical_failures_apart_from_rule_checks() -> None:
    fit = "part does not fit the jaws (thickness 40.0 mm > jaw 30.0 mm)"
    cases = [
        case("paper-sim-hit-00-copy0", "fs+h", ["no magnet on coin", "nail_depth_mm 2 (needs 5)"]),
        case("paper-sim-hit-00-copy1", "fs+h", [fit]),
        case("paper-sim-hit-01-copy0", "fs+h", ["arm collides at (0, 0, 0) m"] * 11, False),
        case("paper-sim-hit-00-copy0", "random", []),
    ]
    assert scene_of("paper-sim-hit-00-copy1") == "paper-sim-hit-00"
    assert physical_failures(cases[0]) == 1 and physical_failures(cases[1]) == 1
    m = config_metrics(cases, "fs+h", cap=11)
    assert (m["cases"], m["scenes"], m["solved"], m["solved_within_budget"]) == (3, 2, 2, 2)
    # hit-00 is solved within 10 in its two copies, hit-01 in none of its one.
    assert m["scenes_solved_within_budget"] == 1
    assert (m["run_budget"], m["censored"]) == (11, 1)
    assert m["failed_attempts"]["mean"] == pytest.approx(14 / 3, abs=1e-4)
    assert m["physical_failures"]["mean"] == pytest.approx(13 / 3, abs=1e-4)
    assert m["rule_checks"]["mean"] == pytest.approx(1 / 3, abs=1e-4)
    assert m["causes"] == {
        "rule": 1, "jaw_fit": 1, "reach": 11, "grasp": 0, "use_short": 1, "vetoed": 0
    }  # fmt: skip
    low, high = m["failed_attempts"]["ci95"]
    assert low <= m["failed_attempts"]["mean"] <= high
    # only the arm's collisions are execution failures: the jaw fit and the short nail are the
    # pairs', the missing magnet a rule
    assert m["execution_failures"]["mean"] == pytest.approx(11 / 3, abs=1e-4)
    assert m["recoveries"] == 0


def test_recoveries_are_summed_over_the_attempts_successful_ones_included() -> None:
    def retried(outcome: Outcome, reason: str, times: int) -> CaseAttempt:
        plain = attempt(outcome, reason)
        assert plain.sim is not None
        return dataclasses.replace(plain, sim=dataclasses.replace(plain.sim, recoveries=times))

    gave_up = retried(Outcome.ATTACH_FAILED, "cannot reach tongs", 2)
    worked = retried(Outcome.SUCCESS, "nail_depth_mm 6", 2)
    base = case("paper-sim-hit-00-copy0", "fs+h", [])
    retried_case = dataclasses.replace(base, attempts=(gave_up, worked), failed_attempts=1)
    assert recoveries(retried_case) == 4 and execution_failures(retried_case) == 1.0
    assert config_metrics([retried_case], "fs+h")["recoveries"] == 4
    # the truth pair given up by the arm: the issue-18 count
    assert base.sim is None and not truth_lost_to_execution(retried_case)


def test_a_recorded_kind_wins_over_the_reasons_words() -> None:
    words = attempt(Outcome.USE_FAILED, "nail_depth_mm 2 (needs 5)")
    assert words.sim is not None and attempt_kind(words) == "construction"
    judged = dataclasses.replace(words, sim=dataclasses.replace(words.sim, kind="execution"))
    assert attempt_kind(judged) == "execution"


def test_a_truth_pair_given_up_by_the_arm_is_counted() -> None:
    lost = case("paper-sim-hit-00-copy0", "fs+h", [])
    gave_up = CaseAttempt(
        "foam",
        "tongs",
        True,
        0.5,
        3,
        0.0,
        SimAttempt(Outcome.ATTACH_FAILED, "cannot reach tongs", 1.0),
    )
    short = CaseAttempt(
        "foam",
        "tongs",
        True,
        0.5,
        3,
        0.0,
        SimAttempt(Outcome.USE_FAILED, "nail_depth_mm 2 (needs 5)", 1.0),
    )
    sim = SimCase(
        seed=0, truth=("foam", "tongs"), reason="", wall_s=0.0, sim_s=0.0, phases_wall_s={}
    )
    by_arm = dataclasses.replace(lost, attempts=(gave_up,), sim=sim)
    by_pair = dataclasses.replace(lost, attempts=(short,), sim=sim)
    assert truth_lost_to_execution(by_arm) and not truth_lost_to_execution(by_pair)
    assert config_metrics([by_arm, by_pair], "fs+h")["truth_lost_to_execution"] == 1


def test_the_paired_difference_pairs_the_same_copy_under_both_configs() -> None:
    from toolsmith.executive.lab.sim_metrics import paired_difference, summary

    cases = [
        case("s-hit-00-copy0", "fs+h", []),
        case("s-hit-00-copy0", "random", ["nail_depth_mm 2 (needs 5)"] * 3),
        case("s-hit-01-copy0", "fs+h", ["nail_depth_mm 1 (needs 5)"]),
        case("s-hit-01-copy0", "random", ["nail_depth_mm 2 (needs 5)"]),
        case("s-hit-02-copy0", "random", []),  # no fs+h case: not paired
    ]
    delta = paired_difference(cases, "fs+h", "random")
    assert delta is not None and delta.mean == pytest.approx(-1.5)
    assert delta.low == pytest.approx(-3.0) and delta.high == pytest.approx(0.0)
    assert paired_difference(cases, "fs+h", "oracle") is None
    assert summary(cases, ("fs+h", "random"))["fs+h"]["physical_vs_random"]["mean"] == -1.5


def test_the_metrics_table_frames_each_config_by_the_oracle_and_random() -> None:
    import dataclasses

    from toolsmith.executive.lab.report import metrics_table
    from toolsmith.planner.case_record import SimCase

    fit = "part does not fit the jaws (thickness 40.0 mm > jaw 30.0 mm)"
    cases = [
        case("s-hit-00-copy0", "random", ["nail_depth_mm 2 (needs 5)"] * 2),
        case("s-hit-01-copy0", "random", [fit, "arm collides at (0, 0, 0) m"]),
        case("s-hit-00-copy0", "fs+h", ["no magnet on coin"]),
        case("s-hit-01-copy0", "fs+h", ["nail_depth_mm 1 (needs 5)"] * 3, False),
        case("s-hit-00-copy0", "oracle", []),
        case("s-hit-01-copy0", "oracle", []),
    ]
    cases = [dataclasses.replace(c, sim=SimCase(0, None, "", 1.0, 1.0)) for c in cases]
    table = metrics_table(cases, ["random", "fs+h", "oracle"], cap=3)
    assert table is not None
    rows = [line for line in table.splitlines()[2:]]
    assert [r.split("|")[1].strip() for r in rows] == ["oracle", "fs+h", "random"]
    # fs+h: physical 0 and 3 (the magnet check is a rule check) against random's 2 and 2.
    fsh = [cell.strip() for cell in rows[1].split("|")[1:-1]]
    assert fsh[:5] == ["fs+h", "1/2", "1/2", "1/2", "1"]
    assert fsh[6].startswith("1.50 [") and fsh[7] == "0.50" and fsh[8] == "0.75"
    assert fsh[9].startswith("-0.50 [") and fsh[10] == "0/0/0/3"
    assert [cell.strip() for cell in rows[2].split("|")[1:-1]][10] == "1/1/0/2"


def test_paired_values_beside_the_physical_failures_compare_totals_successes_and_first_tries() -> (
    None
):
    from toolsmith.executive.lab.report import paired_table
    from toolsmith.executive.lab.sim_metrics import paired_vs, summary

    short = "nail_depth_mm 2 (needs 5)"
    cases = [
        case("s-hit-00-copy0", "fs+h", []),
        case("s-hit-00-copy0", "random", [short] * 2),
        case("s-hit-01-copy0", "fs+h", ["no magnet on coin"] * 3, False),  # capped, unsolved
        case("s-hit-01-copy0", "random", [short]),
    ]
    vs = paired_vs(cases, "fs+h", "random")
    assert vs["failed_attempts"]["mean"] == pytest.approx(0.0)  # (0 - 2) and (3 - 1)
    assert vs["physical_failures"]["mean"] == pytest.approx(-1.5)  # (0 - 2) and (0 - 1)
    # only s-hit-00 was solved by both: its difference alone, no interval to speak of
    assert vs["physical_failures_both_solved"] == {"mean": -2.0, "ci95": [-2.0, -2.0]}
    assert vs["solved_within_budget"]["mean"] == pytest.approx(-0.5)
    assert vs["solved_first_try"]["mean"] == pytest.approx(0.5)
    assert summary(cases, ("fs+h", "random"))["fs+h"]["vs_random"] == vs
    assert summary(cases, ("fs+h", "random"))["fs+h"]["solved_first_try"]["mean"] == 0.5
    table = paired_table(cases, ["fs+h", "random"])
    assert table is not None
    row = [cell.strip() for cell in table.splitlines()[2].split("|")[1:-1]]
    assert row[0] == "fs+h" and row[3] == "-2.00 [-2.00, -2.00] (1)" and row[1].endswith("(2)")
    assert paired_table(cases, ["fs+h"]) is None


def test_the_report_says_the_copies_rule_and_the_ratio_on_the_cases_both_ran() -> None:
    from toolsmith.executive.lab.report import _copies_rule, _random_mean_on

    short = "nail_depth_mm 2 (needs 5)"
    one_copy = [case("s-hit-00-copy0", "fs+h", []), case("s-hit-00-copy0", "random", [short])]
    assert _copies_rule(one_copy) == "its one copy"
    three = [case(f"s-hit-00-copy{k}", "fs+h", []) for k in range(3)]
    assert _copies_rule(three) == "2 of its 3 copies"
    # random ran two scenes, fs+h one: the ratio's baseline is random's mean on that one
    cases = [*one_copy, case("s-hit-01-copy0", "random", [short] * 5)]
    assert _random_mean_on(cases, "fs+h") == 1.0
    assert _random_mean_on(cases, "oracle") is None
