"""The summed face of a guide against the limits each fault meets alone (issue 21).

Two coincident 0.1 m steps passed the per-fault height check that a single 0.2 m step fails, then
diverged mid-run.  Faults on one guide add; every edge's jump and the total offset are checked as a
single fault's would be, and the refusal names the faults that add up there.
"""

import pytest

from hoist_mj.errors import ParameterError
from hoist_mj.model.config_io import config_from_dict

WIDE = {"shoe_travel": 0.3}  # so that the travel limit does not refuse the steps first


def test_coincident_steps_are_one_jump_and_refused_as_one():
    with pytest.raises(ParameterError, match=r"Step.height = 0.2 m is invalid: allowed \|height\| < roller_radius"):
        config_from_dict({"hoist": WIDE, "faults": [{"kind": "step", "height": 0.2}]})
    with pytest.raises(ParameterError) as exc:
        config_from_dict({"hoist": WIDE, "faults": [{"kind": "step", "height": 0.1}, {"kind": "step", "height": 0.1}]})
    msg = str(exc.value)
    assert "\n" not in msg
    assert "guide A: the face jumps by 0.2 m at 8.5 m (faults[0] (step), faults[1] (step) together)" in msg
    assert "allowed |jump| < roller_radius (0.15 m)" in msg


def test_a_step_at_a_profile_end_adds_to_its_jump(tmp_path):
    (tmp_path / "s.csv").write_text("position_m,offset_m\n8.5,0.08\n9.5,0.08\n")
    (tmp_path / "c.toml").write_text('[hoist]\nshoe_travel = 0.3\n[[faults]]\nkind = "step"\nheight = 0.08\n'
                                     '[[faults]]\nkind = "profile"\nfile = "s.csv"\n')
    from hoist_mj.model.config_io import load_config
    with pytest.raises(ParameterError, match=r"the face jumps by 0.16 m at 8.5 m \(faults\[0\] \(step\), "
                                             r"faults\[1\] \(profile\) together\)"):
        load_config(tmp_path / "c.toml")


def test_offsets_that_add_past_the_shoe_travel_are_refused_naming_them():
    with pytest.raises(ParameterError, match=r"guide A: the faults offset its face by up to 0.06 m \(at 9.25 m: "
                                             r"faults\[0\] \(step\), faults\[1\] \(bump\)\), allowed less than "
                                             r"shoe_travel \(0.05 m\)"):
        config_from_dict({"faults": [{"kind": "step", "height": 0.03},
                                     {"kind": "bump", "height": 0.03, "length": 0.5, "position": 9.0}]})


def test_coincident_steps_that_cancel_are_no_edge():
    cfg = config_from_dict({"faults": [{"kind": "step", "height": 0.03}, {"kind": "step", "height": -0.03}]})
    from hoist_mj.model.guide import guide_profiles
    assert len(guide_profiles(cfg.hoist, cfg.scenario)["A"].edges()) == 0


def test_steps_on_different_guides_do_not_add():
    config_from_dict({"hoist": WIDE, "faults": [{"kind": "step", "height": 0.1},
                                                {"kind": "step", "height": 0.1, "side": "B"}]})
