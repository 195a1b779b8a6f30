"""replication.common.files: atomic writes, and folders that a command replaces whole only when they are its own."""

import os
import stat
from pathlib import Path

import pytest

from replication.cli import main
from replication.common.files import OUTPUT_MARKER, check_new_file, check_replaceable_folder, replace_folder


def test_a_users_folder_is_never_replaced(tmp_path, monkeypatch, capsys):
    thesis = tmp_path / "mine" / "thesis.tex"
    thesis.parent.mkdir()
    thesis.write_text("years of work")
    with pytest.raises(ValueError, match=r"holds 1 entries that this package did not write \(thesis.tex\)"):
        check_replaceable_folder(thesis.parent)
    with pytest.raises(ValueError, match="is a file"):
        check_replaceable_folder(thesis)
    monkeypatch.chdir(tmp_path)
    for folder, why in ((".", "current folder"), (str(tmp_path.parent), "holds it"), ("/", "root")):
        with pytest.raises(ValueError, match=why):
            check_replaceable_folder(folder)
    with monkeypatch.context() as home:
        home.setenv("HOME", str(tmp_path / "mine"))
        with pytest.raises(ValueError, match="home folder"):
            check_replaceable_folder(tmp_path / "mine")
    (tmp_path / "repo" / ".git").mkdir(parents=True)
    (tmp_path / "repo" / OUTPUT_MARKER).write_text("")  # even a marked repository is refused
    with pytest.raises(ValueError, match="git repository"):
        check_replaceable_folder(tmp_path / "repo")
    # the command refuses before any work, and the folder keeps every byte
    assert main(["report", "--out", "mine"]) == 2
    assert "did not write" in capsys.readouterr().err and thesis.read_text() == "years of work"
    assert main(["report", "--out", "."]) == 2
    assert "current folder" in capsys.readouterr().err and thesis.exists()


def test_replace_folder_swaps_in_complete_content_marks_it_and_keeps_the_old_on_error(tmp_path):
    out = tmp_path / "report"
    with replace_folder(out) as building:
        (building / "index.html").write_text("one")
    assert (out / "index.html").read_text() == "one" and (out / OUTPUT_MARKER).exists()
    assert stat.S_IMODE(os.stat(out).st_mode) == 0o755  # readable by others, as a report is meant to be
    with pytest.raises(RuntimeError), replace_folder(out) as building:
        (building / "index.html").write_text("half")
        raise RuntimeError("a notebook failed")
    assert (out / "index.html").read_text() == "one"  # the earlier report, untouched
    with replace_folder(out) as building:  # an earlier report of ours is replaced
        (building / "index.html").write_text("two")
    assert (out / "index.html").read_text() == "two"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["report"]  # no temporary folder left beside it


def test_check_new_file_refuses_to_overwrite_without_force(tmp_path):
    path = tmp_path / "arms.gif"
    check_new_file(path, force=False)  # a new file
    path.write_bytes(b"GIF")
    with pytest.raises(ValueError, match=r"exists; pass --force"):
        check_new_file(path, force=False)
    check_new_file(path, force=True)
    with pytest.raises(ValueError, match="not a file"):
        check_new_file(tmp_path, force=True)
    assert Path(path).read_bytes() == b"GIF"


def test_regenerate_refuses_a_users_site_folder_before_any_work(tmp_path, capsys):
    mine = tmp_path / "out" / "site" / "notes.md"
    mine.parent.mkdir(parents=True)
    mine.write_text("mine")
    argv = ["regenerate", "--profile", "smoke", "--output", str(tmp_path / "runs"), "--out", str(tmp_path / "out")]
    assert main(argv) == 2
    assert "the site folder" in capsys.readouterr().err and mine.read_text() == "mine"
    assert not (tmp_path / "runs").exists()  # nothing trained


def test_a_symbolic_link_is_never_replaced(tmp_path):
    target = tmp_path / "real"
    target.mkdir()
    (tmp_path / "link").symlink_to(target)
    with pytest.raises(ValueError, match="symbolic link"):
        check_replaceable_folder(tmp_path / "link")


@pytest.mark.parametrize("name", ["log.csv.xz", "log.csv.gz", "log.csv"])
def test_stored_bytes_compress_by_the_suffix_reproducibly_and_read_back(tmp_path, name):
    """What is written compressed reads back as written, by this package and by pandas (which picks
    the codec by the same suffix), and the same data give the same bytes twice."""
    import pandas as pd

    from replication.common.files import atomic_write_stored, stored_bytes, stored_content

    frame = pd.DataFrame({"episode": range(1, 2001), "final_distance": [round(0.5 / k, 6) for k in range(1, 2001)]})
    text = frame.to_csv(index=False, lineterminator="\n").encode()
    path = atomic_write_stored(tmp_path / name, text)
    assert stored_content(path) == text
    assert stored_bytes(path, text) == path.read_bytes()
    assert pd.read_csv(path).equals(frame)
    magic = {".xz": b"\xfd7zXZ\x00", ".gz": b"\x1f\x8b", ".csv": b"episode"}[path.suffix]
    assert path.read_bytes().startswith(magic)


def test_xz_stores_a_log_in_fewer_bytes_than_gzip():
    from replication.common.files import stored_bytes

    text = "".join(f"{k},{(k * 7919) % 20},{0.5 / k:.6g}\n" for k in range(1, 5001)).encode()
    assert len(stored_bytes("a.csv.xz", text)) < len(stored_bytes("a.csv.gz", text)) < len(text)
