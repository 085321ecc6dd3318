"""scripts/learning_curves.py on hand-made runs: a run that decides every n env steps is drawn
against env steps, with its reward per decision divided by n."""
import json

from tests.agents.conftest import load_script


def _run(folder, hold, reward_per_decision, decisions_per_episode=10):
    folder.mkdir()
    if hold:
        (folder / "config.yaml").write_text(f"algo: ppo\nresidual_hold_steps: {hold}\n")
    rows = [{"timesteps": t, "score_mean": 4.0 - t / 1e5, "wear_total_N": 1.0} for t in (0, 100, 200)]
    (folder / "validation.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (folder / "monitor").mkdir()
    ep = "\n".join(f"{reward_per_decision * decisions_per_episode},{decisions_per_episode},0.0" for _ in range(20))
    (folder / "monitor" / "0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n' + ep + "\n")
    return folder


def test_hold_steps_scale_both_axes(tmp_path, capsys):
    lc = load_script("learning_curves")
    a = _run(tmp_path / "a", 25, -100.0)     # -100 per decision of 25 env steps: -4 per env step
    b = _run(tmp_path / "b", None, -4.0)     # no config: one env step per timestep
    assert lc.hold_steps(a) == 25 and lc.hold_steps(b) == 1
    assert lc.main(["--runs", f"held={a}", "--runs", f"plain={b}", "--out", str(tmp_path / "f.png")]) == 0
    out = capsys.readouterr().out
    assert "| held | 1 | 5000 | 3.998 +- 0.000 | -4.000 +- 0.000 |" in out
    assert "| plain | 1 | 200 | 3.998 +- 0.000 | -4.000 +- 0.000 |" in out
    assert (tmp_path / "f.png").stat().st_size > 0


def test_seeds_of_one_mode_must_share_the_hold(tmp_path, capsys):
    lc = load_script("learning_curves")
    a, b = _run(tmp_path / "a", 25, -100.0), _run(tmp_path / "b", 5, -20.0)
    assert lc.main(["--runs", f"m={a},{b}", "--out", str(tmp_path / "f.png")]) == 2
    assert "different residual_hold_steps [5, 25]" in capsys.readouterr().err


def test_a_continued_run_is_drawn_after_the_run_it_continued(tmp_path, capsys):
    lc = load_script("learning_curves")
    first = _run(tmp_path / "first", None, -4.0)   # validation at 0, 100, 200; 20 episodes of 10 steps
    second = tmp_path / "second"
    second.mkdir()
    (second / "train_info.json").write_text(json.dumps({"resumed_from": str(first / "model.zip")}))
    rows = [{"timesteps": t, "score_mean": 3.0, "wear_total_N": 1.0} for t in (300, 400)]
    (second / "validation.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    (second / "monitor").mkdir()
    ep = "\n".join("-20.0,10,0.0" for _ in range(20))   # -2 per step, ending at 210 ... 400
    (second / "monitor" / "0.monitor.csv").write_text('#{"t_start": 0}\nr,l,t\n' + ep + "\n")
    assert lc.stages(second) == [first, second]
    assert [r["timesteps"] for r in lc.read(second)] == [0, 100, 200, 300, 400]
    rew = lc.reward_per_step(second, [0, 100, 200, 300, 400])
    assert list(rew[1:]) == [-4.0, -4.0, -2.0, -2.0]   # the second run's episodes counted from 200
    # the shipped layout: the earlier run as <run>/resumed_from/, whatever train_info says
    shipped = tmp_path / "shipped"
    (second / "train_info.json").write_text(json.dumps({"resumed_from": "gone/model.zip"}))
    import shutil
    shutil.copytree(second, shipped)
    shutil.copytree(first, shipped / "resumed_from")
    assert lc.stages(shipped) == [shipped / "resumed_from", shipped]
    assert lc.main(["--runs", f"m={shipped}", "--out", str(tmp_path / "f.png")]) == 0
    assert "| m | 1 | 400 | 3.000 +- 0.000 | -2.000 +- 0.000 |" in capsys.readouterr().out
