import json

from groundstation.cli import main
from training.data.synthetic import write_synthetic_dataset
from training.models import load_model_dir


def test_show_params_prints_the_table(capsys):
    assert main(["train", "--show-params", "--axis", "roll"]) == 0
    out = capsys.readouterr().out
    assert "axes: roll" in out
    assert "total: " in out and "8676 deployed" not in out  # one axis: a third of the full network
    assert "1 trained" not in out.splitlines()[-1]


def test_show_params_full_network_matches_the_blob(capsys):
    assert main(["train", "--show-params"]) == 0
    last = capsys.readouterr().out.splitlines()[-1]
    assert last.endswith("8676 deployed")  # 3 sets × (9 arrays × 320 units + 4 scalars)


def test_train_end_to_end_on_synthetic_datasets(tmp_path, capsys):
    write_synthetic_dataset(tmp_path / "data", seed=3, n_flights=3, duration_s=9.0)
    out = tmp_path / "model"
    code = main(
        ["train", "--data", str(tmp_path / "data"), "--out", str(out), "--preset", "tiny", "--epochs", "1"]
    )
    captured = capsys.readouterr()
    assert code == 0
    assert "validation J" in captured.out
    assert "epoch 1" in captured.err and "ETA" in captured.err
    model = load_model_dir(out)
    meta = json.loads((out / "model.json").read_text())
    assert len(meta["training"]["data_sha256"]) == 3
    assert all(len(item["sha256"]) == 64 for item in meta["training"]["data_sha256"])
    assert model.params.n_units == (8, 8, 16)
    # A second run into the same directory is refused without --force, before any training.
    assert main(["train", "--data", str(tmp_path / "data"), "--out", str(out), "--preset", "tiny"]) == 2
    assert "already holds a model" in capsys.readouterr().err


def test_refuses_data_that_is_not_training_grade(tmp_path, capsys):
    (path,) = write_synthetic_dataset(tmp_path / "data", seed=3, n_flights=1, duration_s=9.0)
    manifest = path / "manifest.json"
    content = json.loads(manifest.read_text())
    content["rate_hz"] = 100.0
    manifest.write_text(json.dumps(content))
    code = main(["train", "--data", str(path), "--out", str(tmp_path / "m"), "--preset", "tiny"])
    assert code == 2
    err = capsys.readouterr().err
    assert "not 500 Hz" in err or "rate" in err
    assert not (tmp_path / "m").exists()
