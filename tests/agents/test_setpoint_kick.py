"""scripts/setpoint_kick.py: constant setpoints under a training config's gate. Checked on a wide
curve (R 1200 m, 40 km/h, 10 mm: a few newtons of wear under feedback): the latched gate opens
there and a setpoint of 20 mrad multiplies the wear by more than 20; with the attack-angle test
the gate stays shut and every setpoint's run is feedback's bit for bit; the table; the CLI's
errors (a setpoint beyond the config's authority, a config that is no setpoint residual, an
unknown scenario)."""
from __future__ import annotations

import pytest
import yaml

from tests.agents.conftest import load_script

WIDE = {"name": "wide", "track": "curve", "radius_m": 1200.0, "speed_kmh": 40.0, "cant_mm": 10.0,
        "tangent_m": 25.0, "transition_m": 25.0, "curve_m": 40.0, "tangent_after_m": 20.0}


def test_on_tread_running_the_attack_angle_test_keeps_the_gate_shut(tmp_path, capsys, monkeypatch):
    kick = load_script("setpoint_kick")
    suite = tmp_path / "one.yaml"
    suite.write_text(yaml.safe_dump({"name": "one", "description": "test", "scenarios": [WIDE]}))
    runs = []
    run = kick._run
    monkeypatch.setattr(kick, "ProcessPoolExecutor", _Serial)
    monkeypatch.setattr(kick, "_run", lambda job: runs.append(run(job)) or runs[-1])
    common = ["--suite", str(suite), "--scenarios", "wide", "--workers", "1"]
    assert kick.main([*common, "--config", "configs/train/ppo_torque_setpoint_alpha.yaml",
                      "--setpoints-mrad=-20,0,20"]) == 0
    text = capsys.readouterr().out
    (eq7, _), (minus, g_minus), (zero, g_zero), (plus, g_plus) = runs
    assert minus["totals"] == zero["totals"] == plus["totals"]  # the gate never opened: feedback alone
    assert eq7["totals"] != zero["totals"]
    assert [g.tolist() for g in (*g_minus, *g_zero, *g_plus)] == [[0.0, 0.0]] * 6  # never open, never blocked
    assert "| wide | setpoint +20 mrad |" in text and "| wide | coupled_eq7 |" in text
    wear = zero["totals"]["wear_number_total_N"]
    assert wear < 50.0
    runs.clear()  # the latched gate alone opens on the same run, and a setpoint takes the pairs to their flanges
    assert kick.main([*common, "--config", "configs/train/ppo_torque_setpoint_lock.yaml", "--setpoints-mrad=20"]) == 0
    (_, _), (kicked, g_kicked) = runs
    assert min(g_kicked[0]) > 0.1 and kicked["totals"]["wear_number_total_N"] > 20 * wear


class _Serial:
    """ProcessPoolExecutor's map in this process (so that the runs can be inspected)."""

    def __init__(self, workers):
        pass

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def map(self, fn, jobs):
        return [fn(j) for j in jobs]


@pytest.mark.parametrize("args, message", [
    (["--setpoints-mrad=30"], "each must be within +-20 mrad"),
    (["--config", "configs/train/ppo_torque_envelope.yaml"], "needs residual_base and residual_setpoint_rad"),
    (["--scenarios", "nowhere"], "['nowhere'] not in"),
])
def test_bad_arguments_exit_2_naming_the_field(args, message, capsys):
    kick = load_script("setpoint_kick")
    base = {"--scenarios": "env01", "--config": "configs/train/ppo_torque_setpoint_lock.yaml"}
    argv = [a for k, v in base.items() if k not in args for a in (k, v)] + args
    with pytest.raises(SystemExit) as exc:
        kick.main(["--suite", "envelope", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
