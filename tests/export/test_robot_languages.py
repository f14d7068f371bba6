"""Which controller language each arm gets: URScript for every UR model, RAPID for the ABB
arm, the neutral formats for everyone."""

import pytest

import drake_masonry.export as mut
from drake_masonry.spec.cell import shipped_irb4600_cell, shipped_ur10e_cell
from drake_masonry.spec.errors import InputError


@pytest.mark.parametrize("model", ["ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30"])
def test_every_ur_model_gets_urscript_not_rapid(model):
    cell = shipped_ur10e_cell().model_copy(deep=True)
    cell.robot.model = model
    mut.check_format("urscript", cell)
    mut.check_format("json", cell)
    with pytest.raises(InputError, match=rf"format 'rapid' \(ABB RAPID\) needs a irb4600 cell, "
                                         rf"this cell has '{model}'"):
        mut.check_format("rapid", cell)


def test_the_kuka_arm_gets_the_neutral_formats_only():
    cell = shipped_irb4600_cell().model_copy(deep=True)
    cell.robot.model = "kr120_r2700"
    mut.check_format("csv", cell)
    for fmt in ("rapid", "urscript"):
        with pytest.raises(InputError, match="this cell has 'kr120_r2700'"):
            mut.check_format(fmt, cell)
