"""Attribution: a closed-loop rollout's cycles replayed with one input swapped; the recorded inputs reproduce
each chunk bitwise, and every swap's change of the executed chunk is reported in rad and as a share."""
import json

import numpy as np
import pytest

from rwam_drake.experiments import attribution


def test_each_rolling_cycle_is_replayed_with_every_input_swapped_and_the_figures_are_written(tmp_path):
    out = tmp_path / "attr"
    assert attribution.main(["--tasks", "doll_place", "--seeds", "0", "--duration", "5", "--out", str(out)]) == 0
    rec = json.loads((out / "attribution.json").read_text())
    (roll,) = rec["rollouts"]
    assert roll["task"] == "doll_place" and len(roll["cycles"]) >= 2  # 5 s: the init cycle, then rolling ones
    for c in roll["cycles"]:
        assert c["own_motion_rad"] > 0
        for s in attribution.SWAPS:
            assert np.isfinite(c[s]["change_rad"]) and c[s]["share"] == pytest.approx(c[s]["change_rad"] / c["own_motion_rad"])
    # the observed state drives this policy's chunk far more than anything carried does
    assert rec["summary"]["doll_place"]["state"]["change_rad_median"] > rec["summary"]["doll_place"]["video"]["change_rad_median"]
    assert "| still |" in (out / "attribution.md").read_text()

