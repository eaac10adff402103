"""`roll experiences`, run as a user would: the duration specs of the plans' sub-plans."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from roll_learn.spec_checks import check_specs
from roll_sim.plans import TABLE_PIECES

ROLL = Path(sys.executable).with_name("roll")


def roll(*args: object, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([str(ROLL), *map(str, args)], capture_output=True, text=True, cwd=cwd, timeout=600)


def test_roll_experiences_writes_a_spec_per_step_of_the_table_setting_that_checks_clean(tmp_path) -> None:
    result = roll("experiences", "lay_the_table", "--out", "durations.pl", cwd=tmp_path)
    assert result.returncode == 0, result.stderr
    text = (tmp_path / "durations.pl").read_text()
    for piece in TABLE_PIECES:  # a step each, as the plan runs them
        assert f"raw_experience(set_{piece}_duration_exp," in text
    assert text.count("raw_experience(") == int(result.stdout.split()[1]) > len(TABLE_PIECES)  # and their routines
    assert check_specs([tmp_path / "durations.pl"]) == []


def test_roll_experiences_names_the_plans_it_knows_when_given_another(tmp_path) -> None:
    result = roll("experiences", "make_coffee", cwd=tmp_path)
    assert result.returncode == 2
    assert "no plan make_coffee: write one of prepare_pasta, lay_the_table" in result.stderr
    assert "Traceback" not in result.stderr
