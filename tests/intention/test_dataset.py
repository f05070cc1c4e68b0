import numpy as np
import pytest

from hrcdsl.intention.dataset import (
    Dataset,
    InteractionSequence,
    load_dataset,
    save_dataset,
    slice_windows,
    split,
)
from hrcdsl.intention.errors import DatasetError


def seq(sid, n, label=0, op="p0"):
    t = np.arange(n) * 0.01
    x = np.stack([0.5 + 0.1 * t, np.zeros(n), np.full(n, 0.3)], axis=1)
    f = np.tile([5.0, 0.0, 0.0], (n, 1))
    return InteractionSequence(
        sid, op, label, t, f, x, x.copy(), np.array([[0.5, 0, 0.3], [0.9, 0, 0.3]])
    )


def test_round_trip(tmp_path):
    data = Dataset((seq("a", 130, 1), seq("b", 250, 3, "p1")), {"note": 1})
    save_dataset(tmp_path, data)
    back = load_dataset(tmp_path)
    assert [s.seq_id for s in back.sequences] == ["a", "b"]
    assert back.meta["note"] == 1 and back.meta["rate_hz"] == 100
    for s, r in zip(data.sequences, back.sequences, strict=True):
        assert (s.label, s.operator, len(s)) == (r.label, r.operator, len(r))
        np.testing.assert_allclose(s.force, r.force, rtol=1e-5)
        np.testing.assert_allclose(s.path, r.path, rtol=1e-5)


def test_slicing_drops_short_sequences_and_remainders():
    w = slice_windows([seq("a", 119), seq("b", 120), seq("c", 359, 2)], 120)
    assert len(w) == 1 + 2
    assert w.x.shape == (3, 120, 3)
    assert list(w.y) == [0, 2, 2]
    assert w.seq == ("b", "c", "c")
    # pushing along a straight path: angle 0, on the path, 5 N
    np.testing.assert_allclose(w.x[0, 5], [0.0, 0.0, 5.0 / 30.0], atol=1e-9)


def test_split_is_seeded_80_20():
    w = slice_windows([seq(f"s{i}", 240, i % 4) for i in range(25)])
    tr, te = split(w, seed=3)
    assert (len(tr), len(te)) == (40, 10)
    _tr2, te2 = split(w, seed=3)
    np.testing.assert_array_equal(te.x, te2.x)
    assert split(w, seed=4)[1].seq != te.seq


def test_missing_paths_file_uses_the_reference(tmp_path):
    save_dataset(tmp_path, Dataset((seq("a", 130),)))
    (tmp_path / "paths.csv").unlink()
    back = load_dataset(tmp_path)
    assert back.sequences[0].path.shape == (130, 3)


def _write(tmp_path, text):
    (tmp_path / "samples.csv").write_text(text)
    return tmp_path


HEAD = "sequence,operator,time,fx,fy,fz,x,y,z,rx,ry,rz,label\n"


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("", "no samples"),
        ("a,p,0,1,2,3,0,0,0,0,0,0,X\n", "label 'X' is not one of"),
        ("a,p,0,1,oops,3,0,0,0,0,0,0,C\n", "column 'fy' is not a number"),
        ("a,p,0,1,nan,3,0,0,0,0,0,0,C\n", "column 'fy' is not finite"),
        ("a,p,0,1,2,3,0,0,0,0,0,0,C\na,p,0.01,1,2,3,0,0,0,0,0,0,DC\n", "label changes"),
        (
            "a,p,0,1,2,3,0,0,0,0,0,0,C\nb,p,0,1,2,3,0,0,0,0,0,0,C\na,p,1,1,2,3,0,0,0,0,0,0,C\n",
            "not contiguous",
        ),
        ("a,p,0.02,1,2,3,0,0,0,0,0,0,C\na,p,0.01,1,2,3,0,0,0,0,0,0,C\n", "strictly increasing"),
    ],
)
def test_malformed_samples_give_clear_errors(tmp_path, body, message):
    _write(tmp_path, HEAD + body)
    with pytest.raises(DatasetError, match=message):
        load_dataset(tmp_path)


def test_missing_directory_and_columns(tmp_path):
    with pytest.raises(DatasetError, match=r"no samples\.csv"):
        load_dataset(tmp_path / "nowhere")
    _write(tmp_path, "sequence,time\n")
    with pytest.raises(DatasetError, match="lacks column"):
        load_dataset(tmp_path)


# -- hostile files (issue 12): every malformed input is a DatasetError with file and line --

ROW = "a,p,{t},1,2,3,0,0,0,0,0,0,C\n"


def _rows(n):
    return "".join(ROW.format(t=i * 0.01) for i in range(n))


@pytest.mark.parametrize(
    ("content", "message"),
    [
        (HEAD.encode() + b"a,p,0,1,2,3,0,0,0,0,0,0,C\na,p\xff,0.01,1,2,3,0,0,0,0,0,0,C\n",
         r"samples\.csv'.*line 3, column 4: byte 0xff is not valid UTF-8"),
        ((HEAD + _rows(2) + "a,p," + "9" * 131_073 + ",1,2,3,0,0,0,0,0,0,C\n").encode(),
         r"samples\.csv'.*line 4: field larger than field limit"),
        ((HEAD + _rows(2) + 'a,"p,0.02,1,2,3,0,0,0,0,0,0,C\n' + _rows(1)).encode(),
         r"samples\.csv'.*line 5: unterminated quoted field"),
        ((HEAD + _rows(2) + "a,p,0.02,1,2,3\n").encode(),
         r"samples\.csv'.*line 4: 6 field\(s\), the header has 13"),
        ((HEAD + _rows(1) + "a,p,0.02,1,2,3,0,0,0,0,0,0,C,extra\n").encode(),
         r"samples\.csv'.*line 3: 14 field\(s\), the header has 13"),
    ],
    ids=["non-utf8", "huge-field", "unterminated-quote", "missing-columns", "extra-column"],
)
def test_hostile_samples_are_dataset_errors_with_line(tmp_path, content, message):
    (tmp_path / "samples.csv").write_bytes(content)
    with pytest.raises(DatasetError, match=message):
        load_dataset(tmp_path)


def test_deeply_nested_meta_is_a_dataset_error(tmp_path):
    _write(tmp_path, HEAD + _rows(3))
    (tmp_path / "meta.json").write_text("[" * 100_000 + "]" * 100_000)
    with pytest.raises(DatasetError, match=r"meta\.json'.*nested too deeply"):
        load_dataset(tmp_path)


def test_meta_and_paths_that_are_not_files_are_refused(tmp_path):
    import os

    _write(tmp_path, HEAD + _rows(3))
    os.mkfifo(tmp_path / "paths.csv")
    with pytest.raises(DatasetError, match=r"paths\.csv'.*FIFO"):
        load_dataset(tmp_path)
    (tmp_path / "paths.csv").unlink()
    (tmp_path / "meta.json").symlink_to("/dev/zero")
    with pytest.raises(DatasetError, match=r"meta\.json'.*character device"):
        load_dataset(tmp_path)


def test_train_cli_reports_a_bad_dataset_with_exit_2(tmp_path, capsys):
    from hrcdsl.cli import main

    (tmp_path / "samples.csv").write_bytes(HEAD.encode() + b"a,\xfe\n")
    assert main(["train", "--data", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "samples.csv" in err and "line 2" in err
