"""scripts/setpoint_kick.py: constant setpoints under a training config's gate. Checked on a wide
curve (R 1200 m, 40 km/h, 10 mm: a few newtons of wear under feedback): the latched gate opens
there and a setpoint of 20 mrad multiplies the wear by more than 20; with the attack-angle test
the gate stays shut and every setpoint's run is feedback's bit for bit; the table; the CLI's
errors (a setpoint beyond the config's authority, a config that is no setpoint residual, an
unknown scenario). With ``--policies`` on a wide curve run slowly on a strong cant (the pairs
at their inner flanges at a large attack angle), the attack-angle band shuts the gate for good
where the plain attack-angle test keeps it open, and the attack-angle column stays inside the
band."""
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
    assert [g.tolist() for g in (*g_minus[:2], *g_zero[:2], *g_plus[:2])] == [[0.0, 0.0]] * 6  # never open, never blocked
    assert "| wide | setpoint +20 mrad |" in text and "| wide | coupled_eq7 |" in text
    wear = zero["totals"]["wear_number_total_N"]
    assert wear < 50.0
    runs.clear()  # the latched gate alone opens on the same run, and a setpoint takes the pairs to their flanges
    assert kick.main([*common, "--config", "configs/train/ppo_torque_setpoint_lock.yaml", "--setpoints-mrad=20"]) == 0
    (_, _), (kicked, g_kicked) = runs
    assert min(g_kicked[0]) > 0.1 and kicked["totals"]["wear_number_total_N"] > 20 * wear


CANTED = {"name": "canted", "track": "curve", "radius_m": 600.0, "speed_kmh": 20.0, "cant_mm": 150.0,
          "tangent_m": 20.0, "transition_m": 20.0, "curve_m": 30.0, "tangent_after_m": 10.0}


def test_policies_run_under_their_own_gates_and_the_band_blocks_the_lock_its_angle_leaves(tmp_path, capsys,
                                                                                          monkeypatch):
    import gymnasium as gym

    import agents.registry as registry
    from agents.controllers import LearnedPolicy
    from agents.train import load_config

    kick = load_script("setpoint_kick")
    suite = tmp_path / "one.yaml"
    suite.write_text(yaml.safe_dump({"name": "one", "description": "test", "scenarios": [CANTED]}))
    real = registry.make_controller

    def policy_of_config(spec):  # a "policy file" = a training config answering a setpoint of 0 (feedback)
        if not str(spec).endswith(".yaml"):
            return real(spec)
        config = load_config(spec)
        base = real(config["residual_base"])
        probe = gym.make("irw_gym/CoupledBogie-v0", **base.env_kwargs)
        model = kick._Constant(probe.observation_space, probe.unwrapped.layout.n_couplings, 0.0)
        probe.close()
        return LearnedPolicy(model, config=config, base=base, name=str(spec))

    runs = []
    run = kick._run
    monkeypatch.setattr(registry, "make_controller", policy_of_config)
    monkeypatch.setattr(kick, "ProcessPoolExecutor", _Serial)
    monkeypatch.setattr(kick, "_run", lambda job: runs.append(run(job)) or runs[-1])
    alpha, band = "configs/train/ppo_torque_setpoint_alpha.yaml", "configs/train/ppo_torque_setpoint_band.yaml"
    assert kick.main(["--suite", str(suite), "--workers", "1", "--policies", f"{alpha},{band}"]) == 0
    text = capsys.readouterr().out
    (eq7, _), (plain, (open_a, blocked_a, angle_a)), (banded, (open_b, blocked_b, angle_b)) = runs
    assert plain["totals"] == banded["totals"]  # a setpoint of 0 is feedback whatever the gate
    assert plain["totals"]["flange_contact_share"] > 0.5  # at the flanges for most of the run
    assert blocked_a.max() == 0.0 and blocked_b.max() > 0.1  # the band shuts a lock for good, the plain test never
    assert (open_b < open_a).all()
    lo, hi = 1e-3 * load_config(band)["residual_flange_lock_alpha_mrad"], 1e-3 * load_config(band)[
        "residual_flange_lock_alpha_max_mrad"]
    assert all(lo <= a <= hi for a in angle_b if a == a)  # NaN: never locked
    row = next(line for line in text.splitlines() if line.startswith("| canted | ppo_torque_setpoint_band.yaml |"))
    assert row.rstrip(" |").endswith(" / ".join(f"{a * 1e3:.1f}" for a in angle_b))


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
    (["--policies", "feedback"], "not a setpoint residual"),
])
def test_bad_arguments_exit_2_naming_the_field(args, message, capsys):
    kick = load_script("setpoint_kick")
    base = {"--scenarios": "env01", "--config": "configs/train/ppo_torque_setpoint_lock.yaml"}
    skip = set(args) | ({"--config"} if "--policies" in args else set())  # --policies replaces --config
    argv = [a for k, v in base.items() if k not in skip for a in (k, v)] + args
    with pytest.raises(SystemExit) as exc:
        kick.main(["--suite", "envelope", *argv])
    assert exc.value.code == 2
    assert message in capsys.readouterr().err
