"""snake-experiment friction through the graph recovers the law the sim was given."""

import json
import subprocess

import pytest

pytestmark = pytest.mark.integration


def run(*args, timeout=300):
    res = subprocess.run(list(args), capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, res.stderr[-3000:]
    return res


@pytest.mark.parametrize(
    ("model", "params"),
    [
        ("coulomb", {"mu_coulomb": 0.35}),
        ("viscous", {"mu_coulomb": 0.2, "mu_viscous": 25.0}),
    ],
)
def test_friction_experiment_recovers_the_sims_law(tmp_path, model, params):
    out = tmp_path / "out"
    given = [f"--param=friction.model:={model}"]
    given += [f"--param=friction.{k}:={v}" for k, v in params.items()]
    run("snake-experiment", "friction", "--speeds", "1,3,6,9,12", "--out", str(out), *given)
    s = json.loads((out / "summary.json").read_text())
    assert s["best_model"] == model
    assert s["parameters"]["robot.module_count"] == 4
    best = next(f for f in s["fits"] if f["model"] == model)
    for name, true in params.items():
        se = best["stderr"][name]
        # the quasi-static sim is exact up to float rounding: allow 1 % or 4 sigma
        assert abs(best["params"][name] - true) <= max(4 * (se or 0.0), 0.01 * true), name
    assert s["asymmetry"]["symmetric"] is True
    assert "friction_fits.png" in s["figures"]
    # The runner was the only commander and gives the sim up when its profile ends:
    # the sim never waited out sim.lock_timeout for commands that had stopped.
    sim_log = (out / "logs" / "bag" / "kinematic_sim.log").read_text()
    assert "sim.lock_timeout" not in sim_log
