import numpy as np
import pytest

from hrcdsl import cli
from hrcdsl.intention.dataset import save_dataset, slice_windows, split
from hrcdsl.intention.generate import PRESETS, Actor, generate
from hrcdsl.intention.train import TrainConfig, evaluate, train


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    data = generate(24, seed=5, backend="kinematic", physics_hz=500.0)
    d = tmp_path_factory.mktemp("tiny")
    save_dataset(d, data)
    return d, data


def test_generator_is_seeded_and_balanced(tiny):
    _, data = tiny
    one = generate(2, seed=7, backend="kinematic", physics_hz=500.0)
    two = generate(2, seed=7, backend="kinematic", physics_hz=500.0)
    np.testing.assert_array_equal(one.sequences[1].force, two.sequences[1].force)
    assert one.meta == two.meta
    assert [s.label for s in data.sequences[:8]] == [0, 1, 2, 3] * 2
    assert all(s.time[1] - s.time[0] == pytest.approx(0.01) for s in data.sequences)


def test_actors_act_their_class():
    rng = np.random.default_rng(0)
    person = PRESETS["train"].sample(rng)
    x0, goal = np.zeros(3), np.array([0.3, 0.0, 0.0])
    x, v = np.array([0.1, 0.0, 0.0]), np.array([0.1, 0.0, 0.0])
    f = {
        c: Actor(c, person, x0, goal, 3.0, np.random.default_rng(1)).force(1.0, x, v, 1e-3)
        for c in range(4)
    }
    assert f[0][0] > 0  # C pushes along the plan
    assert f[2][0] < 0  # O pulls against the motion
    assert abs(f[1][0]) < np.linalg.norm(f[1])  # DC has a lateral part


def test_training_on_a_tiny_generated_set_beats_chance(tiny):
    _, data = tiny
    w = slice_windows(data.sequences)
    tr, te = split(w, seed=0)
    cfg = TrainConfig(hidden=8, train_steps=10, epochs=12, batch_size=8, lr=0.02, seed=0)
    res = train(cfg, tr, te)
    assert res.best_epoch >= 1
    # "beats chance" on data the model never saw: neither trained on nor used to pick
    # the best epoch (te is the early-stopping split): fresh sequences by other people
    held = slice_windows(generate(8, seed=1005, backend="kinematic", physics_hz=500.0).sequences)
    assert len(held) > 0 and not any(np.array_equal(a, b) for a in held.x[:4] for b in w.x)
    ev = evaluate(res.model, held)
    # chance is 0.25; measured (seeded): 0.56 per step, 0.6 per window (10 windows)
    assert ev.step_accuracy > 0.4 and ev.accuracy > 0.4
    assert ev.confusion.sum() == len(held)
    again = train(TrainConfig(hidden=8, train_steps=10, epochs=2, batch_size=8, seed=0), tr, te)
    again2 = train(TrainConfig(hidden=8, train_steps=10, epochs=2, batch_size=8, seed=0), tr, te)
    assert again.history == again2.history  # deterministic per seed


def test_cli_info_and_train(tiny, tmp_path, capsys):
    d, _ = tiny
    assert cli.main(["dataset", "info", str(d)]) == 0
    out = capsys.readouterr().out
    assert "24 sequences" in out and "80/20 split" in out
    model = tmp_path / "m.pt"
    assert (
        cli.main(
            [
                "train",
                "--data",
                str(d),
                "--epochs",
                "1",
                "--hidden",
                "4",
                "--quiet",
                "--out",
                str(model),
            ]
        )
        == 0
    )
    assert model.is_file()
    assert "confusion" not in capsys.readouterr().err


def test_cli_errors_are_one_line(tmp_path, capsys):
    assert cli.main(["train", "--data", str(tmp_path / "none"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "no samples.csv" in err[0]
    assert cli.main(["train", "--data", str(tmp_path), "--report"]) == 2
    assert "--heldout" in capsys.readouterr().err
    assert cli.main(["dataset", "generate", "--out", str(tmp_path), "--sequences", "0"]) == 2


@pytest.mark.slow
def test_pybullet_generation_matches_the_kinematic_plant():
    pb = generate(1, seed=9, backend="pybullet").sequences[0]
    again = generate(1, seed=9, backend="pybullet").sequences[0]
    np.testing.assert_array_equal(pb.force, again.force)  # deterministic per seed
    np.testing.assert_array_equal(pb.position, again.position)
    kin = generate(1, seed=9, backend="kinematic").sequences[0]
    assert len(pb) == len(kin)
    hp, hk = pb.snapshots(), kin.snapshots()
    assert np.max(np.abs(hp[:, 1] - hk[:, 1])) < 0.005  # d_h within 5 mm
    assert abs(np.median(hp[:, 2]) - np.median(hk[:, 2])) < 1.0  # N


def test_cli_generate_and_report(tiny, tmp_path, capsys):
    out = tmp_path / "gen"
    argv = [
        "dataset",
        "generate",
        "--out",
        str(out),
        "--sequences",
        "2",
        "--seed",
        "3",
        "--backend",
        "kinematic",
        "--physics-hz",
        "500",
        "--quiet",
    ]
    assert cli.main(argv) == 0
    assert (out / "samples.csv").is_file() and (out / "meta.json").is_file()
    assert "wrote 2 sequences (kinematic" in capsys.readouterr().out
    d, _ = tiny
    held = tmp_path / "held"
    save_dataset(
        held, generate(8, seed=11, preset="heldout", backend="kinematic", physics_hz=500.0)
    )
    figs, md = tmp_path / "figs", tmp_path / "report.md"
    argv = [
        "train",
        "--data",
        str(d),
        "--epochs",
        "1",
        "--hidden",
        "4",
        "--quiet",
        "--report",
        "--heldout",
        str(held),
        "--figures",
        str(figs),
        "--report-out",
        str(md),
    ]
    assert cli.main(argv) == 0
    text = md.read_text()
    assert "| LSTM |" in text and "| FF |" in text and "spikes/s" in text
    assert (figs / "fig5_lstm_classification.png").stat().st_size > 1000
    assert (figs / "fig6_lstm_vs_ff.png").stat().st_size > 1000
    # the same operators in both sets are refused
    argv = ["train", "--data", str(d), "--epochs", "1", "--quiet", "--report", "--heldout", str(d)]
    assert cli.main(argv) == 2
    assert "held-out operators also appear" in capsys.readouterr().err


def test_early_stopping_stops_patience_epochs_after_the_best(tiny):
    _, data = tiny
    tr, te = split(slice_windows(data.sequences), seed=0)
    cfg = TrainConfig(hidden=4, train_steps=20, epochs=40, patience=2, batch_size=16, seed=1)
    res = train(cfg, tr, te)
    assert len(res.history) < 40
    assert len(res.history) == res.best_epoch + 2
