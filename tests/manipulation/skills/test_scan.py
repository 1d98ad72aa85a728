"""The scan skill: the spectrometer in the hand reads 331 values over an object, or says why not."""

from __future__ import annotations

import numpy as np
import pytest
from skill_worlds import skill_world

from toolsmith.manipulation.errors import ManipulationError
from toolsmith.manipulation.skills import ScanSkill, run_skill
from toolsmith.manipulation.skills.scan import SCAN_STANDOFF_M, true_scan_target
from toolsmith.worlds.spectrometer import WAVELENGTHS_NM


def test_scan_over_the_object_reads_its_spectrum() -> None:
    with skill_world("cooking-flip-eggs", spectrometer=True) as (_, ctx):
        result = run_skill(ScanSkill(ctx, "metal_square", true_scan_target(ctx, "metal_square")))
        assert result.success, result.reason
        assert result.measured["read_other_object"] == 0.0
        reading = result.spectrum
        assert reading is not None
        assert reading.values.shape == (331,)
        np.testing.assert_array_equal(reading.wavelengths_nm, WAVELENGTHS_NM)
        assert reading.wavelengths_nm[0] == 740.0 and reading.wavelengths_nm[-1] == 1070.0
        assert result.measured["sensor_distance_m"] == pytest.approx(SCAN_STANDOFF_M, abs=0.01)
        assert result.reason.startswith("scanned metal_square")
        assert 0.2 < result.sim_time_s < 3.0


def test_scan_finds_the_surface_of_a_toothed_part() -> None:
    # The claw's bounding-box centre lies between its teeth: the hand must move over a tooth.
    with skill_world("cleaning-rake-blocks", spectrometer=True) as (_, ctx):
        result = run_skill(ScanSkill(ctx, "plastic_claw", true_scan_target(ctx, "plastic_claw")))
        assert result.success, result.reason
        assert result.spectrum is not None and result.spectrum.values.shape == (331,)


def test_scan_beside_the_object_fails_with_a_reason() -> None:
    with skill_world("cooking-flip-eggs", spectrometer=True) as (_, ctx):
        x, y, top = true_scan_target(ctx, "metal_square")
        result = run_skill(ScanSkill(ctx, "metal_square", (x, y - 0.12, top)))
        assert not result.success
        assert result.spectrum is None
        assert result.reason == "spectrometer not over metal_square (it sees the table)"


def test_a_scan_aimed_at_a_neighbour_reads_the_neighbour() -> None:
    # What the sensor reads is what lies under it: aimed at the foam, the scan "for" the metal
    # square reads foam, and says so only in its measurement.
    with skill_world("cooking-flip-eggs", spectrometer=True) as (_, ctx):
        foam = true_scan_target(ctx, "yellow_foam")
        result = run_skill(ScanSkill(ctx, "metal_square", foam))
        assert result.success and result.measured["read_other_object"] == 1.0
        alone = run_skill(ScanSkill(ctx, "yellow_foam", foam))
        assert result.spectrum is not None and alone.spectrum is not None
        assert result.spectrum.values.shape == alone.spectrum.values.shape


def test_scan_polls_one_step_at_a_time() -> None:
    with skill_world("cooking-flip-eggs", spectrometer=True) as (_, ctx):
        skill = ScanSkill(ctx, "yellow_foam", true_scan_target(ctx, "yellow_foam"))
        skill.start()
        steps = 0
        while not skill.step(1):
            steps += 1
            assert skill.result is None
        assert skill.result is not None and skill.result.success
        assert skill.sim_time_s == pytest.approx(steps * ctx.executor.sim_dt)  # one per step


def test_scan_needs_a_spectrometer_and_a_known_object() -> None:
    with (
        skill_world("cooking-flip-eggs") as (_, ctx),
        pytest.raises(ManipulationError, match="no spectrometer"),
    ):
        ScanSkill(ctx, "metal_square", (0.5, 0.0, 0.62))
    with (
        skill_world("cooking-flip-eggs", spectrometer=True) as (_, ctx),
        pytest.raises(ManipulationError, match=r"unknown object 'anvil'"),
    ):
        ScanSkill(ctx, "anvil", (0.5, 0.0, 0.62))


@pytest.mark.parametrize(("offset_m", "reads"), [(0.005, True), (0.01, True), (0.12, False)])
def test_a_scan_aimed_off_by_a_perception_error_still_reads_within_the_object(
    offset_m: float, reads: bool
) -> None:
    # The executive aims from the camera's cloud, which can be off by millimetres; within the
    # object the reading is its own, beyond it the scan fails cleanly with the reason.
    with skill_world("cooking-flip-eggs", spectrometer=True) as (_, ctx):
        x, y, top = true_scan_target(ctx, "metal_square")
        result = run_skill(ScanSkill(ctx, "metal_square", (x + offset_m, y, top)))
        assert result.success is reads, result.reason
        if reads:
            assert result.measured["read_other_object"] == 0.0
        else:
            assert result.reason.startswith("spectrometer not over metal_square (it sees")
