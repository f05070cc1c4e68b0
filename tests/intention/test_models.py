import pickle

import pytest
import torch

from hrcdsl.errors import HrcError
from hrcdsl.intention.errors import ModelFileError
from hrcdsl.intention.models import FFNet, LstmNet, load_model, save_model


def _x():
    torch.manual_seed(1)
    return torch.rand(2, 7, 3)


@pytest.mark.parametrize("net", [LstmNet(8), FFNet()])
def test_round_trip_gives_identical_outputs(tmp_path, net):
    path = tmp_path / "m.pt"
    save_model(net, path, {"note": "test"})
    loaded = load_model(path)
    assert type(loaded.model) is type(net)
    assert loaded.meta == {"note": "test"}
    with torch.no_grad():
        assert torch.equal(net.probabilities(_x()), loaded.model.probabilities(_x()))


def test_missing_file(tmp_path):
    with pytest.raises(ModelFileError, match="no such file"):
        load_model(tmp_path / "nope.pt")


def test_corrupted_bytes(tmp_path):
    path = tmp_path / "m.pt"
    save_model(LstmNet(8), path)
    data = bytearray(path.read_bytes())
    path.write_bytes(bytes(data[: len(data) // 2]))
    with pytest.raises(ModelFileError, match="not a readable model file") as err:
        load_model(path)
    assert isinstance(err.value, HrcError)
    assert err.value.path == str(path)


def test_garbage_file(tmp_path):
    path = tmp_path / "m.pt"
    path.write_bytes(b"\x00\x01 this is not a model")
    with pytest.raises(ModelFileError):
        load_model(path)


class Evil:
    def __reduce__(self):
        return (print, ("pwned",))


def test_arbitrary_pickles_are_refused(tmp_path, capsys):
    path = tmp_path / "m.pt"
    with path.open("wb") as fh:
        pickle.dump({"format": "hrcdsl-intention", "x": Evil()}, fh)
    with pytest.raises(ModelFileError):
        load_model(path)
    assert "pwned" not in capsys.readouterr().out


def _payload(tmp_path):
    path = tmp_path / "m.pt"
    save_model(LstmNet(8), path)
    return path, torch.load(path, weights_only=True)


def test_wrong_shapes_are_reported(tmp_path):
    path, payload = _payload(tmp_path)
    payload["hidden"] = 16  # claims 16 cells, weights are for 8
    torch.save(payload, path)
    with pytest.raises(ModelFileError, match=r"shape \(32, 3\), expected \(64, 3\)"):
        load_model(path)


def test_missing_parameter_and_wrong_format(tmp_path):
    path, payload = _payload(tmp_path)
    del payload["state_dict"]["head.bias"]
    torch.save(payload, path)
    with pytest.raises(ModelFileError, match="missing"):
        load_model(path)
    torch.save([1, 2, 3], path)
    with pytest.raises(ModelFileError, match="not an hrcdsl-intention file"):
        load_model(path)


def test_nan_weights_and_other_feature_scales(tmp_path):
    path, payload = _payload(tmp_path)
    payload["state_dict"]["head.bias"][0] = float("nan")
    torch.save(payload, path)
    with pytest.raises(ModelFileError, match="NaN"):
        load_model(path)
    path, payload = _payload(tmp_path)
    payload["feature_scales"] = [3.14, 0.2, 30.0]
    torch.save(payload, path)
    with pytest.raises(ModelFileError, match="feature scales"):
        load_model(path)
