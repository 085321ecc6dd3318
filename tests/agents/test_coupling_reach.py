"""scripts/coupling_reach.py: the hindsight search of torque histories over a spring. Checked: the
torque history follows the track phases it is defined on (tangent, entry transition, circular,
either hand), its first given trials are eq. (7) and passive_best bit for bit (runs of the
evaluator's own controllers), and the CLI's table, JSON and output refusal."""
from __future__ import annotations

import json

import gymnasium as gym
import numpy as np
import pytest

import irw_gym  # noqa: F401
from agents.controllers import PassiveController, observed
from agents.evaluate import evaluate_one
from irw_gym.physics.scenario import Scenario
from tests.agents.conftest import load_script

S_CURVE = Scenario(name="s", track="s-curve", radius_m=300.0, speed_kmh=60.0, cant_mm=40.0, tangent_m=20.0,
                   transition_m=20.0, curve_m=40.0, middle_tangent_m=15.0, tangent_after_m=10.0)
# the knife edge of tests/agents/test_feedback_and_oracle.py on a plant with k_sx 20 % low
KNIFE_SOFT = Scenario(name="knife", track="curve", radius_m=200.0, speed_kmh=40.0, cant_mm=20.0, tangent_m=36.0,
                      transition_m=30.0, curve_m=60.0, tangent_after_m=25.0,
                      vehicle_overrides={"secondary_irw.kx_N_per_m": 96000.0})


def test_the_torque_history_follows_the_track_phases_of_both_hands():
    cr = load_script("coupling_reach")
    T = np.array([[1000.0, 2000.0, 6000.0], [-3000.0, -500.0, 4000.0]])
    V = S_CURVE.speed_kmh / 3.6
    ctrl = cr.phase_torque(123456.0, T, S_CURVE.radius_m, S_CURVE.curve_m / V)
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=S_CURVE, max_episode_time_s=None, **ctrl.env_kwargs)
    obs, _ = env.reset(seed=0)
    ctrl.bind(env)
    u = env.unwrapped
    assert u.k_passive == pytest.approx(123456.0)  # the spring is the env's
    rows = []  # (curvature per coupling, commanded torque per coupling [N m])
    done = False
    while not done:
        a, _ = ctrl.predict(obs)
        rows.append((observed(u, obs, "curvature"), np.asarray(a, dtype=np.float64) * 15e3))
        obs, _, term, trunc, _ = env.step(a)
        done = term or trunc
    env.close()
    k = np.array([r[0] for r in rows])
    tau = np.array([r[1] for r in rows])
    for j in range(2):
        kj, tj = k[:, j], tau[:, j]
        assert np.all(tj[np.abs(kj) < 1e-4] == 0.0)  # tangent: no torque
        circ = np.abs(kj) >= 0.99 / S_CURVE.radius_m
        for hand in (1.0, -1.0):  # each arc of the S-curve, sign(kappa) x T: c0 at its start, c1 by its end
            idx = np.flatnonzero(circ & (np.sign(kj) == hand))
            assert len(idx) > 10
            signed = tj[idx] * hand
            assert signed[0] == pytest.approx(T[j, 1], rel=1e-6)
            # the arc takes curve_m / V: the ramp ends within a few steps of the arc's end
            assert signed[-1] == pytest.approx(T[j, 2], rel=0.05)
            assert np.all(np.diff(signed) * np.sign(T[j, 2] - T[j, 1]) >= -1e-6)  # monotone
        entry = (np.abs(kj) >= 1e-4) & ~circ
        first_circ = np.flatnonzero(circ)[0]
        before = np.flatnonzero(entry[:first_circ])
        assert len(before) > 5 and np.allclose(tj[before] * np.sign(kj[before]), T[j, 0])


def test_the_given_trials_are_eq7_and_passive_best_and_the_cli_writes_and_refuses(tmp_path, capsys):
    cr = load_script("coupling_reach")
    eq7 = evaluate_one(KNIFE_SOFT, "coupled_eq7", record=False)
    k7 = eq7["controller_info"]["k_psi_N_m_per_rad"]
    soft = evaluate_one(KNIFE_SOFT, PassiveController(0.8 * k7), record=False, label="passive_best")
    tangent = {"scenario": "t", "controller": "coupled_eq7", "scenario_fields": {"track": "tangent"}, "totals": {}}
    src = tmp_path / "results.json"
    src.write_text(json.dumps({"results": [eq7, soft, tangent]}))
    out = tmp_path / "reach.json"
    assert cr.main([str(src), "--trials", "3", "--workers", "1", "--json-out", str(out)]) == 0
    text = capsys.readouterr().out
    trials = json.loads(out.read_text())["searches"][0]["trials"]
    w = [t["wear_number_total_N"] for t in trials]
    assert w[0] == eq7["totals"]["wear_number_total_N"]  # bit for bit: the spring alone at s = 1
    assert w[1] == soft["totals"]["wear_number_total_N"]  # and at passive_best's factor
    assert trials[2]["params"]["c0_0"] == -10e3
    assert w[1] != w[0] and w[2] not in (w[0], w[1])  # three different runs
    best = min(w)
    assert f"| knife | {w[0]:.0f} | {w[1]:.0f} | {best:.0f} |" in text
    # --from prints the saved searches' table without running
    assert cr.main([str(src), "--from", str(out)]) == 0
    assert f"| knife | {w[0]:.0f} | {w[1]:.0f} | {best:.0f} |" in capsys.readouterr().out
    # the last column is the best trial that keeps the per-scenario rule against eq. (7): a saved search
    # whose best trial runs at the flange for 50 % more of the time than eq. (7) (a loss) gives the next one
    e = eq7["totals"]
    fake = [{"params": trials[0]["params"], **{k: e[k] for k in trials[0] if k != "params"}}]
    fake.append(dict(fake[0], wear_number_total_N=0.5 * w[0], flange_contact_share=e["flange_contact_share"] + 0.5))
    fake.append(dict(fake[0], wear_number_total_N=0.8 * w[0]))
    saved = tmp_path / "fake.json"
    saved.write_text(json.dumps({"trials": 3, "seed": 0, "searches": [{"scenario": "knife", "trials": fake}]}))
    assert cr.main([str(src), "--from", str(saved)]) == 0
    row = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("| knife |"))
    assert row.startswith(f"| knife | {w[0]:.0f} | {w[1]:.0f} | {0.5 * w[0]:.0f} |")
    assert row.endswith(f"| no | {0.8 * w[0]:.0f} |")
    # an existing output is refused without --force, and left as it was
    before = out.read_text()
    assert cr.main([str(src), "--trials", "1", "--workers", "1", "--json-out", str(out)]) == 2
    assert "exists; use --force" in capsys.readouterr().err and out.read_text() == before
    # --resume keeps the saved searches and runs only the curves they lack: a second curve "knife2" (the
    # same scenario, half the wear in the source, so --share 0.5 chooses only "knife"); its fresh seeded
    # search repeats knife's trials bit for bit, and knife's saved search is kept as it was
    twin = [json.loads(json.dumps(r)) | {"scenario": "knife2"} for r in (eq7, soft)]
    twin[0]["totals"]["wear_number_total_N"] *= 0.5
    src.write_text(json.dumps({"results": [eq7, soft, *twin, tangent]}))
    out2 = tmp_path / "reach2.json"
    assert cr.main([str(src), "--share", "1", "--trials", "2", "--workers", "1", "--resume", str(out)]) == 2
    assert "has --trials 3 --seed 0, this run --trials 2 --seed 0" in capsys.readouterr().err
    assert cr.main([str(src), "--share", "1", "--trials", "3", "--workers", "1", "--resume", str(out),
                    "--json-out", str(out2)]) == 0
    text = capsys.readouterr().out
    assert "= 3 runs on 1 workers" in text  # knife2 only
    both = {s["scenario"]: s["trials"] for s in json.loads(out2.read_text())["searches"]}
    assert both["knife"] == trials and both["knife2"] == trials
    assert f"| knife2 | {w[0] / 2:.0f} | {w[1]:.0f} | {best:.0f} |" in text
    # a saved search of a curve this --share does not choose is refused
    assert cr.main([str(src), "--share", "0.5", "--trials", "3", "--workers", "1", "--resume", str(out2)]) == 2
    assert "searched ['knife2'], which this --share does not choose" in capsys.readouterr().err
    for bad, msg in ((["--share", "1.5"], "--share must be in (0, 1]"),
                     (["--from", str(out), "--json-out", str(tmp_path / "x.json")], "give one of them"),
                     (["--from", str(out), "--resume", str(out)], "give one of them")):
        with pytest.raises(SystemExit):
            cr.main([str(src), *bad])
        assert msg in capsys.readouterr().err
