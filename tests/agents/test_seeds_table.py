"""scripts/seeds_table.py (mean +- sd over seeds) and scripts/ship_seeds.py's path scrubbing,
on hand-made inputs."""
import json
import zipfile

import pytest

from tests.agents.conftest import REPO, load_script


def _r(controller, scenario, wear, track="curve"):
    return {"scenario": scenario, "controller": controller, "scenario_fields": {"track": track},
            "totals": {"wear_number_total_N": wear, "flange_contact_share": 0.1, "max_Y_over_Q": 0.3,
                       "derailed": False, "restoring_distance_m": 40.0 if track == "tangent" else None}}


def test_mean_and_sd_over_seeds(tmp_path, capsys):
    res = [_r("coupled_eq7", "a", 100.0), _r("coupled_eq7", "b", 300.0), _r("coupled_eq7", "t", 5.0, "tangent")]
    for seed, (wa, wb) in enumerate([(100.0, 300.0), (50.0, 250.0), (150.0, 350.0)]):  # totals 400, 300, 500
        res += [_r(f"learned_x_s{seed}", "a", wa), _r(f"learned_x_s{seed}", "b", wb),
                _r(f"learned_x_s{seed}", "t", 5.0, "tangent")]
    res += [_r("feedback", "a", 110.0), _r("feedback", "b", 330.0), _r("feedback", "t", 5.0, "tangent")]
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"results": res}))
    assert load_script("seeds_table").main([str(f)]) == 0
    out = capsys.readouterr().out
    assert "| feedback | – | 440 | 1.100 | – | 1.000 | 0 | 0 |" in out  # a controller without seeds, as it is
    row = next(line for line in out.splitlines() if line.startswith("| learned_x |"))
    assert "| 3 | 400 ± 100 | 1.000 ± 0.250 |" in row  # sample sd (ddof 1)
    # scenarios with a loss (> 1.05 x eq. 7 + 20 N): seed 0 none, seed 1 none, seed 2 both curves
    assert "| 0.7 ± 1.2 |" in row


def test_several_files_read_as_one_and_not_two_suites(tmp_path, capsys):
    ref = [_r("coupled_eq7", "a", 100.0), _r("coupled_eq7", "b", 300.0)]
    seeds = [_r(f"learned_x_s{k}", n, w) for k in range(2) for n, w in (("a", 100.0 + k), ("b", 300.0))]
    one, a, b = tmp_path / "one.json", tmp_path / "a.json", tmp_path / "b.json"
    one.write_text(json.dumps({"results": ref + seeds}))
    a.write_text(json.dumps({"results": ref}))
    b.write_text(json.dumps({"results": seeds}))
    table = load_script("seeds_table")
    assert table.main([str(one)]) == 0
    whole = capsys.readouterr().out
    assert table.main([str(a), str(b)]) == 0
    assert capsys.readouterr().out == whole
    assert table.main([str(a), str(one)]) == 2  # coupled_eq7 on a twice
    assert "coupled_eq7 on a is in an earlier file" in capsys.readouterr().err
    other = _r("learned_x_s2", "a", 50.0, track="tangent")  # another suite's "a"
    b.write_text(json.dumps({"results": [other]}))
    assert table.main([str(a), str(b)]) == 2
    assert "scenario a differs" in capsys.readouterr().err
    assert table.main([str(a), str(tmp_path / "none.json")]) == 2
    assert "none.json: not readable" in capsys.readouterr().err
    b.write_text(json.dumps({"rows": []}))
    assert table.main([str(b)]) == 2
    assert "no 'results' list" in capsys.readouterr().err


def test_needs_the_reference(tmp_path, capsys):
    f = tmp_path / "r.json"
    f.write_text(json.dumps({"results": [_r("learned_x_s0", "a", 1.0)]}))
    assert load_script("seeds_table").main([str(f)]) == 2
    assert "coupled_eq7" in capsys.readouterr().err


def test_shipped_files_carry_no_machine_path(tmp_path):
    ship = load_script("ship_seeds")
    assert ship.portable_command("irw-train --config c.yaml --seed 1 --log-folder /some/abs/dir --run-name x\n"
                                 "# cwd: /some/where\n") == \
        "irw-train --config c.yaml --seed 1 --log-folder runs/envelope --run-name x\n"
    assert ship.portable_command("irw-train --config c.yaml --seed 11 --resume /abs/r/x/model.zip --log-folder /abs/d "
                                 "--run-name x\n", "runs/envelope_c1", "runs/envelope/x/model.zip") == \
        "irw-train --config c.yaml --seed 11 --resume runs/envelope/x/model.zip --log-folder runs/envelope_c1 " \
        "--run-name x\n"
    src, dst = tmp_path / "a.zip", tmp_path / "b.zip"
    with zipfile.ZipFile(src, "w") as z:
        z.writestr("data", json.dumps({"tensorboard_log": "/some/abs/dir/tb", "gamma": 0.99}))
        z.writestr("policy.pth", b"\x00\x01")
    ship.scrub_zip(src, dst)
    with zipfile.ZipFile(dst) as z:
        assert json.loads(z.read("data")) == {"tensorboard_log": None, "gamma": 0.99}
        assert z.read("policy.pth") == b"\x00\x01"


def _run_record(run, score: float, resumed_from, command: str) -> None:
    """The record irw-train leaves in a run folder, as ship_seeds.py reads it (hand-made)."""
    (run / "monitor").mkdir(parents=True)
    (run / "monitor" / "0.monitor.csv").write_text("r,l,t\n")
    (run / "validation.jsonl").write_text(json.dumps({"timesteps": 0, "score_mean": score}) + "\n")
    (run / "train_info.json").write_text(json.dumps({"resumed_from": resumed_from}))
    (run / "command.txt").write_text(command)


def test_a_continued_run_is_shipped_with_the_run_it_continued(tmp_path):
    ship = load_script("ship_seeds")
    first, second = tmp_path / "a" / "torque_s0", tmp_path / "b" / "torque_s0"
    for run, cmd, src in ((first, "--log-folder a", None),
                          (second, f"--resume {first}/model.zip --log-folder b", str(first / "model.zip"))):
        _run_record(run, 1.0, src, f"irw-train --config c.yaml {cmd} --run-name torque_s0\n# cwd: /x\n")
    dst = tmp_path / "shipped"
    assert ship.copy_run(second, dst) == "runs/envelope_c1"
    assert (dst / "command.txt").read_text() == ("irw-train --config c.yaml --resume runs/envelope/torque_s0/model.zip "
                                                 "--log-folder runs/envelope_c1 --run-name torque_s0\n")
    assert (dst / "resumed_from" / "command.txt").read_text() == \
        "irw-train --config c.yaml --log-folder runs/envelope --run-name torque_s0\n"
    assert (dst / "resumed_from" / "monitor" / "0.monitor.csv").is_file()
    assert not (dst / "resumed_from" / "resumed_from").exists()


def test_shipping_again_replaces_only_the_tools_own_files(tmp_path, monkeypatch):
    ship = load_script("ship_seeds")
    monkeypatch.setattr(ship, "ROOT", tmp_path)
    monkeypatch.setattr(ship, "PRETRAINED", tmp_path / "pretrained")
    logs = tmp_path / "runs"
    for seed, score in enumerate((2.0, 1.0, 3.0)):
        run = logs / f"torque_s{seed}"
        _run_record(run, score, None, f"irw-train --config c.yaml --seed {seed} --log-folder runs\n")
        with zipfile.ZipFile(run / "model.zip", "w") as z:
            z.writestr("data", json.dumps({"tensorboard_log": "/abs/tb"}))
    seed0 = tmp_path / "pretrained" / "seeds" / "learned_torque_s0"
    (seed0 / "resumed_from" / "monitor").mkdir(parents=True)  # an earlier shipping's continued run
    (seed0 / "resumed_from" / "validation.jsonl").write_text("{}\n")
    (seed0 / "resumed_from" / "monitor" / "0.monitor.csv").write_text("r,l,t\n")
    (seed0 / "notes.txt").write_text("a user's file")
    args = ["--log-folder", str(logs), "--mode", "torque"]
    assert ship.main(args) == 2  # the earlier seed folder is a target: --force needed
    assert (seed0 / "resumed_from" / "validation.jsonl").is_file()
    assert ship.main(args + ["--force"]) == 0
    assert not (seed0 / "resumed_from" / "validation.jsonl").exists()  # no stale predecessor
    assert not (seed0 / "resumed_from" / "monitor" / "0.monitor.csv").exists()
    assert (seed0 / "notes.txt").read_text() == "a user's file"
    assert (seed0 / "validation.jsonl").is_file() and (seed0 / "command.txt").is_file()
    with zipfile.ZipFile(tmp_path / "pretrained" / "learned_torque.zip") as z:  # the median: seed 0
        assert json.loads(z.read("data"))["tensorboard_log"] is None


@pytest.mark.parametrize("mode", ["torque", "stiffness"])
def test_shipped_seeds_are_complete(mode):
    seeds = sorted((REPO / "agents" / "pretrained" / "seeds").glob(f"learned_{mode}_s*.zip"))
    assert len(seeds) >= 3
    for z in seeds:
        folder = z.with_suffix("")
        assert (folder / "validation.jsonl").is_file() and (folder / "train_info.json").is_file()
        assert json.loads(zipfile.ZipFile(z).read("data"))["tensorboard_log"] is None  # no path of the machine
