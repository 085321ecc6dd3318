"""Every controller passes the same interface test; passive presets are really those configurations;
the classical controllers act on the observation alone; the registry takes a toy controller;
policy files: missing / corrupted give a clear error, older configs are read as the same env."""

from __future__ import annotations

import shutil
import zipfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import irw_gym  # noqa: F401
from agents import controllers as C
from agents import feedback as F
from agents import registry as R
from agents import sb3io
from agents.passive_best import fingerprint
from irw_gym.physics.theory import coupling_stiffness, k_psi_eq7

SCENARIO = "paper_curve_short"


def _controllers(smoke_run: Path):
    out = [R.make_controller(n) for n in R.controller_names()] + [R.make_controller("k_psi=200000")]
    out.append(R.load_policy(smoke_run / "model.zip", name="smoke"))
    return out


def test_every_controller_same_interface(smoke_run):
    for ctrl in _controllers(smoke_run):
        kw = ctrl.env_kwargs
        assert {"action_mode", "coupling", "observation_mode"} <= set(kw), ctrl.name
        env = gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, **kw)
        obs, _ = env.reset(seed=0)
        oracle = ctrl.name == "passive_best"  # its search (13 episodes) has its own test (test_feedback_and_oracle)
        if oracle:
            ctrl.table[fingerprint(env.unwrapped.episode.scenario, env.unwrapped.vehicle)] = 1.1 * k_psi_eq7()
        ctrl.bind(env)
        assert not oracle or ctrl.source == "table"
        a, state = ctrl.predict(obs)
        assert a.shape == (2,) and a.dtype == np.float32 and np.all(np.abs(a) <= 1.0), ctrl.name
        assert state is None
        a2, _ = ctrl.predict(obs, state=None, episode_start=np.array([True]), deterministic=True)
        np.testing.assert_allclose(a, a2)
        if getattr(ctrl, "stepwise", False):  # a held decision or a latched gate: one observation per step
            with pytest.raises(ValueError, match="one observation per env step, not a batch"):
                ctrl.predict(np.stack([obs, obs, obs]))
        else:
            batch, _ = ctrl.predict(np.stack([obs, obs, obs]))
            assert batch.shape == (3, 2)
        for _ in range(5):
            obs, r, term, trunc, info = env.step(ctrl.predict(obs)[0])
            assert np.isfinite(r) and not term
        assert isinstance(ctrl.describe(), dict) and ctrl.describe()["name"] == ctrl.name
        env.close()


@pytest.mark.parametrize("preset", ["single_axle", "two_axle", "coupled_eq7"])
def test_passive_presets_get_their_spring_from_the_env(preset):
    """The env builds the preset's spring (coupling kwarg); the controller acts with 0 and
    refuses an env with another spring."""
    ctrl = C.PassiveController(preset)
    assert ctrl.env_kwargs["coupling"] == preset and ctrl.env_kwargs["action_mode"] == "torque"
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, **ctrl.env_kwargs)
    obs, _ = env.reset(seed=0)
    with pytest.raises(RuntimeError, match="bind"):
        ctrl.predict(obs)
    ctrl.bind(env)
    sim = env.unwrapped.sim
    want = coupling_stiffness("coupled" if preset == "coupled_eq7" else preset, sim.params)
    assert sim.k_spring == pytest.approx(want) and ctrl.k_psi == pytest.approx(want)
    assert np.all(ctrl.predict(obs)[0] == 0.0)
    if preset == "coupled_eq7":
        assert want == pytest.approx(k_psi_eq7(sim.params))
    other = "two_axle" if preset != "two_axle" else "single_axle"
    wrong = gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, coupling=other)
    wrong.reset(seed=0)
    with pytest.raises(ValueError, match=f"coupling={preset!r}"):
        ctrl.bind(wrong)


def test_passive_explicit_k_psi_is_checked():
    assert C.PassiveController(2e5).env_kwargs["coupling"] == 2e5
    for bad in (-1.0, float("nan"), 2e9):
        with pytest.raises(ValueError, match="k_psi"):
            R.make_controller(f"k_psi={bad}")


def _sensor_env(ctrl, scenario="tangent_offset", **kw):
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=scenario, **{**ctrl.env_kwargs, **kw})
    obs, _ = env.reset(seed=0)
    return env, obs


def test_classical_feedback_sign():
    """A front wheelset left of centre is yawed to the right (negative torque on the front frame):
    the lateral feedback terms, from the lateral displacement sensors (noise-free here), against
    the simulator's displacements of each coupling's two wheelsets."""
    ctrl = C.ClassicalController(k_y_N_per_m=1e5, k_cm_N_per_m=-3e4, schedule=None)
    env, obs = _sensor_env(ctrl, sensor_noise_std=0.0)
    for _ in range(40):  # yaw the pairs apart: the two wheelsets of a pair are displaced differently
        obs, *_ = env.step(np.array([0.5, -0.5], np.float32))
    ctrl.bind(env)
    sim, L = env.unwrapped.sim, env.unwrapped.layout
    y = sim.lateral_displacements()
    yf, yr = (np.array([y[getattr(c, k)] for c in L.couplings]) for k in ("front_wheelset", "rear_wheelset"))
    want = 1e5 * (yr - yf) - 3e4 * 0.5 * (yf + yr)
    assert np.abs(yr - yf).min() > 1e-5  # no trivial zero
    np.testing.assert_allclose(ctrl.torque(obs), want, rtol=1e-5)


def test_classical_acts_on_the_observation_alone():
    """Both classical controllers bind and act with the simulator taken away from the env; their
    action changes with the observation's sensor blocks as the law says (unscaled with the
    table's scales) and maps to physical units through the env's action type."""
    for name in ("classical", "classical_stiffness"):
        ctrl = R.make_controller(name)
        env, obs = _sensor_env(ctrl, scenario=SCENARIO)
        u = env.unwrapped
        curv = u.observation_structure["curvature"]
        while np.abs(obs[curv] * u.obs_table.scale[curv]).min() < 1e-3:  # until both couplings are in the curve
            obs, *_ = env.step(np.zeros(u.layout.n_couplings, np.float32))
        sim, u.sim = u.sim, None  # nothing may read it
        try:
            ctrl.bind(env)
            a = ctrl.predict(obs)[0]
            sl = u.observation_structure["speed"]
            faster = obs.copy()
            faster[sl] = obs[sl] * 1.5  # 1.5 x the measured speed: more cant deficiency
            a_fast = ctrl.predict(faster)[0]
        finally:
            u.sim = sim
        m = ctrl.measure(obs)
        np.testing.assert_allclose(m["speed"], obs[sl] * u.obs_table.scale[sl])
        kappa, cant, v = m["curvature"], m["cant"], float(m["speed"][0])
        assert np.all(np.abs(kappa) > 1e-3)  # in the curve
        f = ctrl.stiffness_factor(kappa, cant, v)
        k7 = np.array([c.k_psi_eq7_N_m_per_rad for c in u.layout.couplings])
        if name == "classical_stiffness":
            want = u.action_type.from_physical(f * k7)
        else:
            dpsi = m["coupling_relative_yaw"]
            want = u.action_type.from_physical(-(f * k7 - u.k_passive) * dpsi)
        np.testing.assert_allclose(a, np.clip(want, -1, 1), rtol=1e-5, atol=1e-7)
        assert not np.allclose(a, a_fast), name  # the speed sensor moves the schedule


def test_classical_controllers_read_no_simulator():
    import re

    text = (Path(C.__file__).parent / "controllers.py").read_text()
    assert not re.search(r"\.sim\b|\bsim\.", text)


def test_a_toy_controller_in_a_few_lines():
    """A controller registered in a few lines is known to make_controller, the README table and
    irw-eval (in this process), with the env kwargs it asked for."""
    from agents import evaluate

    class Constant(C.Controller):
        name = "toy_constant"
        needs_binding = True

        def _act(self, obs, deterministic):
            return np.full(self.n_couplings, 0.1)

    R.register_controller("toy_constant", Constant, "0.1 x 15 kN m on every coupling",
                          {"action_mode": "torque", "coupling": "single_axle", "observation_mode": "sensors"})
    try:
        assert "toy_constant" in R.controller_names() and "`toy_constant`" in R.markdown_table()
        res = evaluate.evaluate_one(SCENARIO, "toy_constant", record=False)
        assert res["env_kwargs"]["coupling"] == "single_axle"
        assert res["totals"]["actuator_peak_torque_Nm"] == pytest.approx(1500.0, rel=1e-6)
        assert evaluate.main(["--scenario", SCENARIO, "--controllers", "toy_constant", "--workers", "1",
                              "--no-progress"]) == 0
    finally:
        R.unregister_controller("toy_constant")
    assert "toy_constant" not in R.controller_names()
    with pytest.raises(ValueError, match="unknown controller"):
        R.make_controller("toy_constant")


def test_registry_env_kwargs_are_the_controllers():
    for name in R.controller_names():
        assert R.controller_spec(name).env_kwargs() == R.make_controller(name).env_kwargs, name
    assert R.residual_base_names() == ["classical", "classical_stiffness", "feedback", "feedback_stiffness",
                                       "feedback_flange_passive", "feedback_stiffness_flange_passive"]
    with pytest.raises(ValueError, match="name"):
        R.register_controller("a,b", C.PassiveController, "bad name")


def test_unknown_controller_name():
    with pytest.raises(ValueError, match="unknown controller"):
        R.make_controller("pid_magic")


def test_missing_policy_file(tmp_path):
    with pytest.raises(C.PolicyLoadError, match="not found"):
        R.load_policy(tmp_path / "nothing.zip")


def _strip_members(src: Path, dst: Path, drop=(sb3io.MEMBER_CONFIG, sb3io.MEMBER_VECNORMALIZE)) -> Path:
    """A copy of a policy zip without (some of) its irw_gym members: the plain SB3 zip."""
    with zipfile.ZipFile(src) as zin, zipfile.ZipFile(dst, "w") as zout:
        for info in zin.infolist():
            if info.filename not in drop:
                zout.writestr(info, zin.read(info))
    return dst


def test_corrupted_policy_files(tmp_path, smoke_run):
    bad = tmp_path / "garbage.zip"
    bad.write_bytes(b"this is not a zip file at all" * 10)
    with pytest.raises(C.PolicyLoadError, match="not an SB3 model zip"):
        R.load_policy(bad)
    trunc = tmp_path / "truncated.zip"
    data = (smoke_run / "model.zip").read_bytes()
    trunc.write_bytes(data[: len(data) // 2])
    with pytest.raises(C.PolicyLoadError):
        R.load_policy(trunc)
    # the older layout: statistics missing although the config beside says VecNormalize was used
    lone = tmp_path / "lone"
    lone.mkdir()
    _strip_members(smoke_run / "model.zip", lone / "model.zip")
    shutil.copy(smoke_run / "config.yaml", lone / "config.yaml")
    with pytest.raises(C.PolicyLoadError, match="VecNormalize"):
        R.load_policy(lone / "model.zip")
    (lone / "vecnormalize.pkl").write_bytes(b"\x80\x04garbage")
    with pytest.raises(C.PolicyLoadError, match="unreadable"):
        R.load_policy(lone / "model.zip")


@pytest.mark.parametrize("name", R.LEARNED_NAMES)
def test_shipped_policy_is_complete_by_itself(tmp_path, name):
    """A shipped policy zip copied alone acts exactly like the shipped one; stripped of its parts
    (a bare SB3 zip) it is refused with the file named, never run as another controller."""
    src = R.PRETRAINED_DIR / f"{name}.zip"
    assert sorted(p.name for p in R.PRETRAINED_DIR.iterdir() if p.name.startswith(name)) == [f"{name}.zip"]
    alone = tmp_path / "copy" / f"{name}.zip"
    alone.parent.mkdir()
    shutil.copy(src, alone)
    ref, cp = R.make_controller(name), R.load_policy(alone)
    assert cp.sources == {"config": "embedded", "normalization": "embedded"}
    assert cp.env_kwargs == ref.env_kwargs and cp.config == ref.config
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, **ref.env_kwargs)
    obs, _ = env.reset(seed=0)
    ref.bind(env)
    cp.bind(env)
    for _ in range(3):
        a = ref.predict(obs)[0]
        np.testing.assert_array_equal(a, cp.predict(obs)[0])
        obs, *_ = env.step(a)
    env.close()
    # SB3's own loader reads the self-contained file (it ignores the extra members)
    model = sb3io.algo_class(ref.config["algo"]).load(str(alone), device="cpu")
    assert model.observation_space.shape == ref.model.observation_space.shape
    bare = _strip_members(src, tmp_path / f"bare_{name}.zip")
    with pytest.raises(C.PolicyLoadError, match=f"bare_{name}.zip.*no training config"):
        R.load_policy(bare)
    no_stats = _strip_members(src, tmp_path / f"nostats_{name}.zip", drop=(sb3io.MEMBER_VECNORMALIZE,))
    with pytest.raises(C.PolicyLoadError, match=f"nostats_{name}.zip.*VecNormalize"):
        R.load_policy(no_stats)


def test_bare_policy_zip_exits_2_in_irw_eval(tmp_path, capsys):
    from agents import evaluate

    bare = _strip_members(R.PRETRAINED_DIR / "learned_torque.zip", tmp_path / "learned_torque.zip")
    assert evaluate.main(["--quick", "--controllers", str(bare), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert str(bare) in err and "incomplete" in err


def test_agents_have_no_import_cycle():
    """The agents modules import one way: sb3io <- controllers <- registry <- evaluate <- tuning
    (train reads sb3io, the registry and validation, which runs the evaluator); no module imports
    one further down (not even inside a function)."""
    import ast

    order = ["sb3io", "controllers", "registry", "evaluate", "validation", "tuning"]
    allowed_train = {"agents.sb3io", "agents.registry", "agents.controllers", "agents.validation"}
    for i, mod in enumerate(order + ["train"]):
        tree = ast.parse((Path(C.__file__).parent / f"{mod}.py").read_text())
        imported = {n.module for n in ast.walk(tree) if isinstance(n, ast.ImportFrom) and n.module}
        imported |= {a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names}
        imported |= {f"agents.{a.name}" for n in ast.walk(tree)
                     if isinstance(n, ast.ImportFrom) and n.module == "agents" for a in n.names}
        agents_mods = {m for m in imported if m.startswith("agents.")}
        if mod == "train":
            assert agents_mods <= allowed_train, agents_mods
        else:
            later = {f"agents.{m}" for m in order[i:]} | {"agents.train"}
            assert not agents_mods & later, (mod, agents_mods & later)


def test_action_offset_wrapper():
    env = C.ActionOffsetWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, action_mode="stiffness",
                                         coupling="single_axle"), -1.0 / 3.0)
    np.testing.assert_allclose(env.action(np.zeros(2)), [-1 / 3, -1 / 3])
    np.testing.assert_allclose(env.action(np.array([-1.0, 1.0])), [-1.0, 2 / 3])
    u = env.unwrapped
    u.reset(seed=0)
    np.testing.assert_allclose(u.action_to_command(env.action(np.zeros(2))), k_psi_eq7(u.params), rtol=1e-9)


def test_classical_stiffness_schedule():
    ctrl = C.ClassicalController()
    env = gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, **ctrl.env_kwargs)
    env.reset(seed=0)
    ctrl.bind(env)
    k = np.array([1 / 350.0])
    cant = np.array([np.arcsin(0.06 / 1.5)])
    assert ctrl.stiffness_factor(k, cant, 20 / 3.6)[0] == 0.0  # cant excess: soft (single-axle-like)
    assert ctrl.stiffness_factor(k, cant, 40 / 3.6)[0] == 0.5  # near balance
    assert ctrl.stiffness_factor(k, cant, 60 / 3.6)[0] == 1.0  # cant deficiency: eq. (7)
    assert ctrl.stiffness_factor(np.array([0.0]), np.array([0.0]), 10.0)[0] == C.TANGENT_FACTOR
    with pytest.raises(ValueError, match="schedule"):
        C.ClassicalController(schedule=((0.1, 1.0), (-0.1, 0.0)))


def test_residual_wrapper_zero_residual_is_the_base():
    cant_excess = {"track": "curve", "radius_m": 300.0, "speed_kmh": 25.0, "cant_mm": 80.0, "tangent_m": 36.0,
                   "transition_m": 20.0, "curve_m": 60.0, "tangent_after_m": 25.0}  # schedule factor 0 in the curve
    env = C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario=cant_excess), R.make_controller("classical"),
                            scale=0.2)
    obs, _ = env.reset(seed=0)
    ref = C.ClassicalController()
    ref.bind(env)
    for _ in range(150):  # into the curve, where the schedule acts
        want = ref.predict(obs)[0]
        sim = env.unwrapped.sim
        obs, *_ = env.step(np.zeros(2))
        np.testing.assert_allclose(sim.command, np.clip(want, -1, 1) * sim.params.coupling.torque_limit_Nm, rtol=1e-5)
    assert np.abs(sim.command).max() > 0.0  # the base acts (the schedule in the curve)
    with pytest.raises(TypeError, match="Controller"):
        C.ResidualWrapper(env.env, "classical")


def test_a_curves_only_residual_leaves_the_base_alone_on_tangent_track():
    """residual_curves_only: on tangent track the env gets the base's action whatever the policy
    asks, on the curve base + scale x policy action; the learned policy reproduces it."""
    base, twin = R.make_controller("feedback"), R.make_controller("feedback")  # the twin sees the same observations
    env = C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve_short", **base.env_kwargs),
                            base, scale=0.2, gate=C.ResidualGate(curves_only=True))
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    twin.bind(env)
    seen = set()
    for _ in range(300):  # tangent, then transition and curve
        want, gate = twin.predict(obs)[0], C.curve_gate(u, obs)
        sim = u.sim
        obs, *_ = env.step(np.ones(2))
        np.testing.assert_allclose(sim.command / sim.params.coupling.torque_limit_Nm, np.clip(want + 0.2 * gate, -1, 1),
                                   atol=1e-6)
        seen.update(gate.tolist())
    assert seen == {0.0, 1.0}
    policy = C.LearnedPolicy(_ConstantModel(u.observation_space, 1.0), config={
        "residual_base": "feedback", "action_scale": 0.2, "residual_curves_only": True}, base=R.make_controller("feedback"))
    obs, _ = env.reset(seed=0)
    policy.bind(env)
    twin.bind(env)
    np.testing.assert_allclose(policy.predict(obs)[0], twin.predict(obs)[0], atol=1e-6)  # on the tangent: the base
    with pytest.raises(ValueError, match="residual_curves_only"):
        C.LearnedPolicy(_ConstantModel(u.observation_space, 1.0), config={"residual_curves_only": True})


def test_the_flange_fade_hands_a_pair_near_its_flange_to_the_base():
    """residual_flange_fade_m: the residual's gate is clip((y1 - y) / (y1 - y0), 0, 1) (and
    residual_flange_ramp_m's 1 minus that), y the
    larger |lateral displacement| of the pair's two wheelsets (checked against the simulator's
    own displacements, sensor noise off): on paper_tangent the offset wheelsets start beyond
    y1 (the base alone) and the residual comes back as they restore."""
    y0, y1 = 0.0025, 0.0045
    base, twin = R.make_controller("feedback"), R.make_controller("feedback")
    env = C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_tangent", sensor_noise_std=0.0,
                                     **base.env_kwargs), base, scale=0.2, gate=C.ResidualGate(flange_fade_m=[y0, y1]))
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    twin.bind(env)
    pairs = [[c.front_wheelset, c.rear_wheelset] for c in u.layout.couplings]
    gates = []
    for k in range(400):
        y = np.abs(u.sim.lateral_displacements())
        gate = np.clip((y1 - np.array([y[p].max() for p in pairs])) / (y1 - y0), 0.0, 1.0)
        np.testing.assert_allclose(C.flange_fade(u, obs, y0, y1), gate, atol=1e-4)
        np.testing.assert_allclose(C.ResidualGate(flange_ramp_m=[y0, y1])(u, obs), 1.0 - gate, atol=1e-4)  # the ramp
        want, a = twin.predict(obs)[0], np.full(2, (-1.0) ** k)  # a residual of zero mean: the pairs restore
        obs, *_ = env.step(a)
        np.testing.assert_allclose(u.sim.command / u.sim.params.coupling.torque_limit_Nm,
                                   np.clip(want + 0.2 * gate * a, -1, 1), atol=2e-5)
        gates.append(gate)
    gates = np.array(gates)
    assert gates[0].min() == 0.0 and gates[-1].min() == 1.0 and ((gates > 0) & (gates < 1)).any()
    for bad in ([0.005, 0.003], [0.0, 0.004], [0.002, 0.05], "3 mm", [0.002]):
        with pytest.raises(ValueError, match="residual_flange_fade_m"):
            C.ResidualGate(flange_fade_m=bad)
        with pytest.raises(ValueError, match="residual_flange_ramp_m"):
            C.ResidualGate(flange_ramp_m=bad)


def test_the_flange_lock_gate_opens_on_a_pair_at_one_flange_and_its_own_action_cannot_shut_it():
    """residual_flange_lock: a pair's gate opens once both of its wheelsets have run beyond 4.5 mm
    on one side for 1 s (50 steps) and stays open while one of them leaves the flange (what the
    setpoint is for); one wheelset at its flange (an irregularity's throw) never opens it;
    tangent track resets it. Observations of paper_curve's circular part with the lateral
    displacement block set; the wrapper and the learned policy reset the gate every episode."""
    env = gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve", sensor_noise_std=0.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    for _ in range(700):  # into the circular curve
        obs, *_ = env.step(np.zeros(2))
    sl, scale = u.observation_structure["lateral_displacement_sensor"], u.obs_table.scale
    pairs = np.asarray(u.layout.coupling_irw_pairs)

    def at(y_pairs, kappa=None):
        o = obs.copy()
        y = np.zeros(sl.stop - sl.start)
        y[pairs] = y_pairs
        o[sl] = y / scale[sl]
        if kappa is not None:
            o[u.observation_structure["curvature"]] = kappa
        return o

    gate = C.ResidualGate(flange_lock=True)
    with pytest.raises(RuntimeError, match="reset"):
        gate(u, obs)
    gate.reset(u)
    both_one_alone = at([[0.005, 0.005], [0.006, 0.001]])  # pair I at one flange, pair II one wheelset
    assert [gate(u, both_one_alone).tolist() for _ in range(49)] == [[0.0, 0.0]] * 49
    assert gate(u, both_one_alone).tolist() == [1.0, 0.0]
    freed = at([[0.0, 0.0052], [0.006, 0.001]])  # pair I's front wheelset taken off the flange
    assert all(gate(u, freed).tolist() == [1.0, 0.0] for _ in range(300))
    assert gate(u, at([[0.0, 0.0052], [0.006, 0.001]], kappa=0.0)).tolist() == [0.0, 0.0]  # tangent resets
    with pytest.raises(ValueError, match="one observation per env step"):
        gate(u, np.stack([obs, obs]))
    for bad in ({"flange_lock": 1}, {"flange_lock": True, "flange_ramp_m": [0.0045, 0.0055]},
                {"flange_lock": True, "flange_fade_m": [0.0025, 0.0045]}):
        with pytest.raises(ValueError, match="residual_flange_lock"):
            C.ResidualGate(**bad)
    with pytest.raises(ValueError, match="residual_flange_lock need a residual_base"):
        C.ResidualGate.from_config({"residual_flange_lock": True})
    # training and evaluation reset the gate at every episode and agree step for step
    config = {"residual_base": "feedback", "residual_setpoint_rad": 0.02, "residual_flange_lock": True}
    base = R.make_controller("feedback")
    wrapped = C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve_short", **base.env_kwargs),
                                base, gate=C.ResidualGate.from_config(config), setpoint_rad=0.02)
    policy = C.LearnedPolicy(_ConstantModel(wrapped.unwrapped.observation_space, -0.8), config=config,
                             base=R.make_controller("feedback"))
    opened = []
    for episode in range(2):
        obs, _ = wrapped.reset(seed=episode)
        policy.bind(wrapped)
        for _ in range(300):
            a = policy.predict(obs)[0]
            obs, *_ = wrapped.step(np.full(2, -0.8))
            np.testing.assert_allclose(a, wrapped.unwrapped.sim.command / wrapped.unwrapped.sim.params.coupling
                                       .torque_limit_Nm, atol=1e-6)
            opened.append(wrapped.gate._lock.state.copy())
    assert np.array(opened).max(axis=0).tolist() == [1, 1]  # both pairs reach one flange there: the gate opened


def _pair_at_flange():
    """An env run into paper_curve's circular part, ``feedback`` bound to it, and ``at(alpha)``:
    its observation with pair I at one flange (5 mm) at both attack angles alpha [rad] (the
    lateral displacement and frame-yaw blocks set), pair II on the tread."""
    env = gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve", sensor_noise_std=0.0)
    u = env.unwrapped
    obs, _ = env.reset(seed=0)
    for _ in range(700):  # into the circular curve
        obs, *_ = env.step(np.zeros(2))
    base = R.make_controller("feedback")
    base.bind(env)
    scale, pairs = u.obs_table.scale, np.asarray(u.layout.coupling_irw_pairs)
    sy, sf = u.observation_structure["lateral_displacement_sensor"], u.observation_structure["frame_car_relative_yaw"]

    def at(alpha_rad):
        """pair I at one flange (5 mm) with both attack angles alpha_rad, pair II on the tread"""
        o = obs.copy()
        y = np.zeros(sy.stop - sy.start)
        y[pairs[0]] = 0.005
        o[sy] = y / scale[sy]
        fcy = o[sf] * scale[sf]
        fcy[pairs[0]] += alpha_rad - base.attack_angles(obs)[0]
        o[sf] = fcy / scale[sf]
        return o

    np.testing.assert_allclose(base.attack_angles(at(0.010))[0], [0.010, 0.010], atol=1e-6)
    return u, base, at


def test_the_flange_lock_with_the_attack_angle_test_stays_shut_on_a_pair_running_on_its_tread():
    """residual_flange_lock_alpha_mrad: both wheelsets of a pair beyond 4.5 mm on one side open
    the latched gate only if their attack angles, estimated by the base from the frames' yaw
    sensors, average at least the bound; with small attack angles (tread running next to the
    flange) it stays shut for as long as they last, with 10 mrad it opens after the lock's
    second plus the mean's rise."""
    u, base, at = _pair_at_flange()
    gate = C.ResidualGate(flange_lock=True, flange_lock_alpha_mrad=5.0)
    with pytest.raises(ValueError, match="needs a feedback controller"):
        gate.reset(u, R.make_controller("classical"))
    gate.reset(u, base)
    assert all(gate(u, at(0.002)).tolist() == [0.0, 0.0] for _ in range(500))  # 10 s at 2 mrad: shut
    opened = [gate(u, at(0.010))[0] for _ in range(200)]
    first = opened.index(1.0)
    assert 50 < first < 150 and all(opened[first:])  # the mean reaches 5 mrad in about 0.7 s, then the lock's 1 s
    plain = C.ResidualGate(flange_lock=True)  # without the test: open after the lock's second at 2 mrad
    plain.reset(u)
    assert [plain(u, at(0.002))[0] for _ in range(50)][48:] == [0.0, 1.0]
    for bad, msg in (({"flange_lock_alpha_mrad": 5.0}, "needs residual_flange_lock: true"),
                     ({"flange_lock": True, "flange_lock_alpha_mrad": 0.0}, r"in \(0, 50\] mrad"),
                     ({"flange_lock": True, "flange_lock_alpha_mrad": float("nan")}, r"in \(0, 50\] mrad")):
        with pytest.raises(ValueError, match=msg):
            C.ResidualGate(**bad)
    config = {"residual_base": "feedback", "residual_setpoint_rad": 0.02, "residual_flange_lock": True,
              "residual_flange_lock_alpha_mrad": 5.0}
    policy = C.LearnedPolicy(_ConstantModel(u.observation_space, 0.5), config=config, base=R.make_controller("feedback"))
    assert policy.describe()["residual_flange_lock_alpha_mrad"] == 5.0  # evaluation reads the key


def test_the_attack_angle_band_keeps_the_gate_shut_above_its_bound_and_shuts_a_lock_whose_angle_grows():
    """residual_flange_lock_alpha_max_mrad: a pair at one flange with 20 mrad of attack angle does
    not open a gate of the band [5, 12] mrad; with 10 mrad it opens; when the pair's attack angle
    then grows to 20 mrad the gate shuts as the mean passes 12 mrad and stays shut for the rest of
    the curve (BLOCKED), also once the angle is back at 10 mrad."""
    u, base, at = _pair_at_flange()
    gate = C.ResidualGate(flange_lock=True, flange_lock_alpha_mrad=5.0, flange_lock_alpha_max_mrad=12.0)
    gate.reset(u, base)
    assert all(gate(u, at(0.020)).tolist() == [0.0, 0.0] for _ in range(500))  # 10 s at 20 mrad: shut
    gate.reset(u, base)
    opened = [gate(u, at(0.010))[0] for _ in range(200)]
    assert 50 < opened.index(1.0) < 150 and opened[-1] == 1.0
    grown = [gate(u, at(0.020))[0] for _ in range(100)]
    shut = grown.index(0.0)
    assert 0 < shut < 50 and not any(grown[shut:])  # the mean passes 12 mrad in about 0.3 s
    assert not any(gate(u, at(0.010))[0] for _ in range(300))  # BLOCKED for the rest of the curve
    assert gate.describe()["residual_flange_lock_alpha_max_mrad"] == 12.0
    plain = C.ResidualGate(flange_lock=True, flange_lock_alpha_mrad=5.0)  # without the bound: opens at 20 mrad
    plain.reset(u, base)
    assert any(plain(u, at(0.020))[0] for _ in range(200))
    for bad, msg in (({"flange_lock": True, "flange_lock_alpha_max_mrad": 12.0}, "needs residual_flange_lock_alpha_mrad"),
                     ({"flange_lock": True, "flange_lock_alpha_mrad": 5.0, "flange_lock_alpha_max_mrad": 5.0},
                      "needs residual_flange_lock_alpha_mrad below it"),
                     ({"flange_lock": True, "flange_lock_alpha_mrad": 5.0, "flange_lock_alpha_max_mrad": 60.0},
                      r"residual_flange_lock_alpha_max_mrad must be null or a number in \(0, 50\] mrad")):
        with pytest.raises(ValueError, match=msg):
            C.ResidualGate(**bad)
    with pytest.raises(ValueError, match="alpha_max_rad must be 0 .no bound. or above alpha_min_rad"):
        F.FlangeLock(alpha_min_rad=0.005, alpha_max_rad=0.004)


def test_the_residual_penalty_prices_the_policy_action():
    """reward with residual_penalty w = the reward without it - w x mean((gate x action)^2),
    the same trajectory otherwise."""
    def make(penalty):
        base = R.make_controller("feedback")
        return C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve_short", **base.env_kwargs),
                                 base, scale=0.2, gate=C.ResidualGate(curves_only=True), penalty=penalty)
    plain, priced = make(0.0), make(0.05)
    obs_a, _ = plain.reset(seed=3)
    obs_b, _ = priced.reset(seed=3)
    rng = np.random.default_rng(0)
    charged = 0
    for _ in range(200):
        a = rng.uniform(-1, 1, 2)
        gate = C.curve_gate(priced.unwrapped, obs_b)
        obs_a, r_a, *_ = plain.step(a)
        obs_b, r_b, _, _, info = priced.step(a)
        np.testing.assert_array_equal(obs_a, obs_b)
        np.testing.assert_allclose(r_a - r_b, 0.05 * np.mean((gate * a) ** 2), rtol=1e-9, atol=1e-12)
        charged += bool(info["residual_penalty"] > 0)
    assert 0 < charged < 200  # nothing on the tangent (gate 0), the price on the curve


def test_the_reward_baseline_is_the_twin_episode_of_its_controller():
    """BaselineRewardWrapper: reward = the env's reward - what the baseline earns on a copy of the
    episode. Driven by the baseline itself, every step's reward is exactly 0 (the copy replays the
    env bit for bit: scenario, plant deviations, irregularities, sensor noise); driven by other
    actions, the subtracted reward is that of the baseline alone on a fresh env reset with the same
    seed, and the env's own trajectory is that of the unwrapped env."""
    kw = dict(scenario="random", vary_parameters=True, randomize_sensors=True, **R.make_controller("feedback").env_kwargs)

    def wrapped():
        return C.BaselineRewardWrapper(gym.make("irw_gym/CoupledBogie-v0", **kw), R.make_controller("feedback"))

    env, own = wrapped(), R.make_controller("feedback")
    obs, _ = env.reset(seed=11)
    own.bind(env)
    for _ in range(300):
        obs, r, _, _, info = env.step(own.predict(obs)[0])
        assert r == 0.0 and info["baseline_reward"] < 0.0
    env, plain, alone, base = wrapped(), gym.make("irw_gym/CoupledBogie-v0", **kw), gym.make(
        "irw_gym/CoupledBogie-v0", **kw), R.make_controller("feedback")
    env.reset(seed=12)
    plain.reset(seed=12)
    obs_alone, _ = alone.reset(seed=12)
    base.bind(alone)
    rng = np.random.default_rng(1)
    for _ in range(300):
        a = rng.uniform(-1, 1, 2)
        obs, r, *_, info = env.step(a)
        obs_plain, r_plain, *_ = plain.step(a)
        obs_alone, r_alone, *_ = alone.step(base.predict(obs_alone)[0])
        np.testing.assert_array_equal(obs, obs_plain)
        assert info["baseline_reward"] == r_alone and r == r_plain - r_alone
    with pytest.raises(TypeError, match="baseline must be a Controller"):
        C.BaselineRewardWrapper(plain, "feedback")


def _relative_yaw_error(env, obs):
    """measured relative yaw - radial relative yaw 2 b kappa per coupled pair [rad] (the
    observation's blocks, unscaled), sensor noise off."""
    u = env.unwrapped
    val = {k: obs[u.observation_structure[k]] * u.obs_table.scale[u.observation_structure[k]]
           for k in ("coupling_relative_yaw", "curvature")}
    b = np.array([c.b_m for c in u.layout.couplings])
    return val["coupling_relative_yaw"] - 2.0 * b * val["curvature"]


def _held_residual_run(base_name, action, **kw):
    """A constant residual ``action`` over the registry controller ``base_name`` on paper_curve
    (sensor noise off, curves-only gate, ResidualWrapper ``kw``) for 700 steps, into the circular
    curve (100 m at 40 km/h, from 50 m): the relative yaw error per pair averaged over the last
    50 steps [rad], the coupling commands of every step, the env and its last observation."""
    base = R.make_controller(base_name)
    env = C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve", sensor_noise_std=0.0,
                                     **base.env_kwargs), base, gate=C.ResidualGate(curves_only=True), **kw)
    obs, _ = env.reset(seed=0)
    errs, cmds = [], []
    for _ in range(700):
        obs, *_ = env.step(np.asarray(action, dtype=float))
        errs.append(_relative_yaw_error(env, obs))
        cmds.append(env.unwrapped.sim.command.copy())
    return np.array(errs)[-50:].mean(axis=0), np.array(cmds), env, obs


def test_a_setpoint_residual_holds_what_an_action_residual_cannot():
    """On the circular part of paper_curve the feedback PI's integral cancels a constant
    residual added to its action (the pair stays radial), while a constant setpoint residual
    (residual_setpoint_rad) is held: relative yaw = radial + setpoint_rad x action, pair by
    pair; the zero setpoint is feedback bit for bit; the learned policy reproduces the
    wrapper's action."""
    def run(action, **kw):
        return _held_residual_run("feedback", action, **kw)

    plain, cmd0, *_ = run([0.0, 0.0], scale=0.2)
    pushed, cmd1, *_ = run([1.0, 1.0], scale=0.2)  # +3 kN m on both couplings, held
    zero, cmd2, *_ = run([0.0, 0.0], setpoint_rad=0.02)
    held, _, env, obs = run([0.5, -0.25], setpoint_rad=0.02)
    assert np.abs(plain).max() < 0.5e-3  # feedback holds radial
    assert np.abs(cmd1 - cmd0).max() > 2000.0  # the residual torque is applied ...
    np.testing.assert_allclose(pushed, plain, atol=0.1e-3)  # ... and the integral takes it back out
    np.testing.assert_array_equal(cmd2, cmd0)  # zero setpoint: the base itself
    np.testing.assert_allclose(held - plain, [0.01, -0.005], atol=0.3e-3)  # radial + 10 / -5 mrad
    policy = C.LearnedPolicy(_ConstantModel(env.unwrapped.observation_space, 0.5), config={
        "residual_base": "feedback", "residual_setpoint_rad": 0.02, "residual_curves_only": True},
        base=R.make_controller("feedback"))
    twin = R.make_controller("feedback")
    obs, _ = env.reset(seed=0)
    policy.bind(env)
    twin.bind(env)
    for _ in range(400):
        want = C.residual_env_action(twin, obs, np.full(2, 0.5), gate=C.curve_gate(env.unwrapped, obs),
                                     setpoint_rad=0.02)
        got = policy.predict(obs)[0]
        np.testing.assert_array_equal(got, want.astype(np.float32))
        obs, *_ = env.step(got)
    with pytest.raises(ValueError, match="has no setpoint"):
        C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO), R.make_controller("classical"),
                          setpoint_rad=0.02)
    with pytest.raises(ValueError, match="setpoint_rad must be 2 finite values"):
        twin.set_setpoint([np.nan, 0.0])


def test_a_stiffness_setpoint_is_held_where_the_stiffness_range_allows_and_stops_at_its_bound():
    """The setpoint residual over feedback_stiffness (semi-active, no spring; the shipped
    learned_stiffness's structure): on the circular part of paper_curve a setpoint toward the
    spring-free state (+10 mrad, a softer stiffness) and a small one against it (-5 mrad, a
    stiffer one inside the 0 .. 3 x eq. 7 range) are held pair by pair; one that needs more than
    the range (-20 mrad) ends with the command at its upper bound and the pair short of the
    setpoint, since a stiffness can only resist the relative yaw; the zero setpoint is the base
    bit for bit."""
    def run(action, **kw):
        err, cmds, env, _ = _held_residual_run("feedback_stiffness", action, **kw)
        return err, cmds, env.unwrapped.sim.command_range()

    plain, cmd0, _ = run([0.0, 0.0], scale=0.2)
    zero, cmd1, _ = run([0.0, 0.0], setpoint_rad=0.02)
    held, cmd2, (_, hi) = run([0.5, -0.25], setpoint_rad=0.02)
    short, cmd3, _ = run([-1.0, -1.0], setpoint_rad=0.02)
    assert np.abs(plain).max() < 0.5e-3  # feedback_stiffness holds radial
    np.testing.assert_array_equal(cmd1, cmd0)
    np.testing.assert_allclose(held - plain, [0.01, -0.005], atol=0.5e-3)
    assert cmd2[-50:, 0].mean() < cmd0[-50:, 0].mean() < cmd2[-50:, 1].mean() < hi  # softer / stiffer
    np.testing.assert_array_equal(cmd3[-50:], hi)  # the whole range used ...
    assert np.all(short > -0.012) and np.all(short < -0.003)  # ... and the pair short of -20 mrad


def test_a_held_residual_is_its_env_steps_and_the_policy_holds_it_too():
    """residual_hold_steps n: one wrapper step = n env steps with the same policy action (the
    base acting on each), reward = their sum (penalty included), the same trajectory as n
    single steps; it ends early with the episode. LearnedPolicy asks its model every n steps
    only and holds the action in between."""
    def make(n):
        base = R.make_controller("feedback")
        return C.ResidualWrapper(gym.make("irw_gym/CoupledBogie-v0", scenario="paper_curve_short", **base.env_kwargs),
                                 base, gate=C.ResidualGate(curves_only=True), penalty=0.05, setpoint_rad=0.02,
                                 hold_steps=n)
    held, single = make(7), make(1)
    held.reset(seed=2)
    single.reset(seed=2)
    rng = np.random.default_rng(1)
    ended = False
    while not ended:
        a = rng.uniform(-1, 1, 2)
        obs_h, r_h, term, trunc, info_h = held.step(a)
        r_s, charged = 0.0, 0.0
        for _ in range(7):
            obs_s, r, t_s, tr_s, info_s = single.step(a)
            r_s, charged = r_s + r, charged + info_s["residual_penalty"]
            if t_s or tr_s:
                break
        np.testing.assert_array_equal(obs_h, obs_s)
        assert r_h == pytest.approx(r_s, rel=1e-12, abs=1e-12)
        assert info_h["residual_penalty"] == pytest.approx(charged, rel=1e-12, abs=1e-15)
        assert (term, trunc) == (t_s, tr_s)
        ended = term or trunc
    assert held.unwrapped.sim.time == single.unwrapped.sim.time  # ended together, mid-hold or not

    class Counting(_ConstantModel):
        calls = 0

        def predict(self, obs, **kw):
            Counting.calls += 1
            return super().predict(obs, **kw)

    env = held.unwrapped
    policy = C.LearnedPolicy(Counting(env.observation_space, 0.5), config={
        "residual_base": "feedback", "residual_setpoint_rad": 0.02, "residual_hold_steps": 7},
        base=R.make_controller("feedback"))
    obs, _ = env.reset(seed=0)
    policy.bind(env)
    for _ in range(30):
        obs, *_ = env.step(policy.predict(obs)[0])
    assert Counting.calls == 5  # steps 0, 7, 14, 21, 28
    for bad in (0, 2.5, True, 501):
        with pytest.raises(ValueError, match="residual_hold_steps must be an integer in"):
            C.residual_hold_steps({"residual_base": "feedback", "residual_hold_steps": bad})
    with pytest.raises(ValueError, match="residual_hold_steps needs a residual_base"):
        C.residual_hold_steps({"residual_hold_steps": 5})


class _ConstantModel:
    """An SB3-like model that always answers ``value`` (for the residual tests)."""

    def __init__(self, observation_space, value: float):
        self.observation_space, self.value = observation_space, value

    def predict(self, obs, state=None, episode_start=None, deterministic=True):
        return np.full(np.shape(obs)[:-1] + (2,), self.value, np.float32), state


def test_older_policy_config_is_read_as_the_same_env(tmp_path, smoke_run):
    """A policy file whose config has the deprecated passive_spring loads with the coupling it
    meant (no DeprecationWarning), acts exactly as the upgraded file, and disagreeing keys are
    refused with the file named."""
    import warnings

    import yaml

    pf = sb3io.read_policy_file(smoke_run / "model.zip")
    for flag, coupling in ((True, "coupled_eq7"), (False, "single_axle")):
        ek = {("passive_spring" if k == "coupling" else k): (flag if k == "coupling" else v)
              for k, v in pf.config["env_kwargs"].items()}
        old = tmp_path / f"old_{flag}.zip"
        shutil.copy(smoke_run / "model.zip", old)
        sb3io.embed(old, {**pf.config, "env_kwargs": ek}, pf.normalization)
        assert "passive_spring" in yaml.safe_load(zipfile.ZipFile(old).read(sb3io.MEMBER_CONFIG))["env_kwargs"]
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            ctrl = R.load_policy(old)
            assert ctrl.env_kwargs["coupling"] == coupling and "passive_spring" not in ctrl.env_kwargs
            env = gym.make("irw_gym/CoupledBogie-v0", scenario=SCENARIO, **ctrl.env_kwargs)
            obs, _ = env.reset(seed=0)
            ctrl.bind(env)
        new = R.load_policy(smoke_run / "model.zip") if flag else None
        if new is not None:
            new.bind(env)
            np.testing.assert_array_equal(ctrl.predict(obs)[0], new.predict(obs)[0])
    clash = tmp_path / "clash.zip"
    shutil.copy(smoke_run / "model.zip", clash)
    sb3io.embed(clash, {**pf.config, "env_kwargs": {**pf.config["env_kwargs"], "passive_spring": False}}, pf.normalization)
    with pytest.raises(C.PolicyLoadError, match="clash.zip.*disagree"):
        R.load_policy(clash)


def test_learned_policy_refuses_another_vehicle():
    ctrl = R.make_controller("learned_torque")
    assert ctrl.trained_vehicle == "three_car"
    ctrl.check_vehicle("three_car")
    with pytest.raises(ValueError, match="learned_torque.*three_car.*five_car"):
        ctrl.check_vehicle("five_car")


def test_readme_controller_table_is_the_registry():
    readme = (Path(C.__file__).resolve().parents[1] / "README.md").read_text()
    start = readme.index("<!-- controller registry: generated by agents.registry.markdown_table() -->")
    end = readme.index("<!-- end of the controller registry -->")
    assert readme[start:end].split("-->", 1)[1].strip() == R.markdown_table()


def test_agents_take_counts_from_the_layout():
    """No pair-index arithmetic or spelled-out counts in agents/: pairs come from
    layout.couplings[i].front_wheelset / rear_wheelset (the scan would catch the old forms,
    e.g. ``rates[0] - rates[1]``, ``np.zeros(2)``, ``["I", "II"]``)."""
    import re

    pattern = re.compile(r"""\w\[[0-7]\]\s*[-+]\s*\w+\[[0-7]\]|zeros\(\(?[24]\b|\(0, [24]\)|\["I", "II"\]|range\([24]\)|"""
                         r"""full\([24]\b|\(2,\)""")
    for path in sorted((Path(C.__file__).parent).glob("*.py")):
        code = [ln for ln in path.read_text().splitlines() if not ln.lstrip().startswith("#")]
        hits = [ln for ln in code if pattern.search(ln)]
        assert not hits, (path.name, hits)
    assert pattern.search("rel = rates[0] - rates[1]") and pattern.search("np.zeros(2)")


def test_regate_copies_a_policy_under_another_gate(tmp_path, smoke_run, capsys):
    """python -m agents.controllers gate: the copy carries the new gate keys, acts through that gate
    (load_policy builds it), keeps every other member byte for byte; the source is untouched;
    an existing file, a key that is not a gate key and a gate ResidualGate refuses are errors
    naming them, with nothing written."""
    import yaml

    src = tmp_path / "gated.zip"
    shutil.copy(smoke_run / "model.zip", src)
    pf = sb3io.read_policy_file(src)
    gated = {**pf.config, "residual_base": "feedback", "residual_flange_lock": True,
             "residual_flange_lock_alpha_mrad": 5.0, "residual_flange_lock_alpha_max_mrad": 12.0}
    sb3io.embed(src, gated, pf.normalization)
    before = src.read_bytes()
    out = tmp_path / "gated6.zip"
    assert C.main(["gate", str(src), str(out), "--set", "residual_flange_lock_alpha_mrad=6.0"]) == 0
    assert src.read_bytes() == before
    cfg = yaml.safe_load(zipfile.ZipFile(out).read(sb3io.MEMBER_CONFIG))
    assert cfg == {**gated, "residual_flange_lock_alpha_mrad": 6.0}
    with zipfile.ZipFile(src) as a, zipfile.ZipFile(out) as b:
        others = [n for n in a.namelist() if n != sb3io.MEMBER_CONFIG]
        assert sorted(others) == sorted(n for n in b.namelist() if n != sb3io.MEMBER_CONFIG)
        assert all(a.read(n) == b.read(n) for n in others)
    assert R.load_policy(out).gate.describe()["residual_flange_lock_alpha_mrad"] == 6.0
    for name, key_value, msg in (("gated6.zip", "residual_flange_lock_alpha_mrad=7.0", "gated6.zip exists"),
                                 ("x.zip", "residual_penalty=0.0", "only the gate keys"),
                                 ("y.zip", "residual_flange_lock_alpha_mrad=13.0",
                                  "residual_flange_lock_alpha_max_mrad needs residual_flange_lock_alpha_mrad below it")):
        capsys.readouterr()
        assert C.main(["gate", str(src), str(tmp_path / name), "--set", key_value]) == 2
        assert msg in capsys.readouterr().err
    assert not (tmp_path / "x.zip").exists() and not (tmp_path / "y.zip").exists()
    assert yaml.safe_load(zipfile.ZipFile(out).read(sb3io.MEMBER_CONFIG))["residual_flange_lock_alpha_mrad"] == 6.0
