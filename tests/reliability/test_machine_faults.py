"""Faults that come from the machine, not the scene: the disk fills up at any write, the output
directory is removed or read-only, a checkpoint is damaged. Each gives OutputError (exit code 74
from the CLI) naming the file and what to do, leaves no half-written file under a final name and
the newest checkpoint intact; after the fault is gone, resuming (or, when no checkpoint had been
written yet, running again) ends exactly where an uninterrupted run ends."""
import builtins
import errno
import io
import json
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import meshio
import numpy as np
import pytest

import rankine
from rankine.api import resume, run_to_directory
from rankine.io import checkpoint
from rankine.io.output import OutputError

from .test_checkpoints import assert_same_state, final, physics_columns, stats_rows

OVERRIDES = {"Configuration.particleRadius": 0.04, "Configuration.checkpointInterval": 0.04,
             "Configuration.dataExportFPS": 50.0}
UNTIL = 0.2


def run(out, **kw):
    return run_to_directory(rankine.load_scene("dam_break", OVERRIDES), out, until=UNTIL, preview=False, **kw)


class FullDisk:
    """A disk that fills up at the k-th write() of any file opened for writing under ``root``: that
    write puts half of its bytes on the disk and fails with ENOSPC, as does every later one, until
    ``free()``. (Every writer of rankine opens its files with open(), which this replaces.)"""

    def __init__(self, root: Path, k: float):
        self.root, self.k, self.writes, self.full = str(root), k, 0, False

    def install(self, monkeypatch):
        real = builtins.open

        def open_(file, mode="r", *args, **kw):
            f = real(file, mode, *args, **kw)
            mine = isinstance(file, (str, os.PathLike)) and os.path.abspath(file).startswith(self.root)
            return _Writes(f, self) if mine and any(c in mode for c in "wax+") else f

        monkeypatch.setattr(builtins, "open", open_)
        monkeypatch.setattr(io, "open", open_)

    def free(self):
        self.k, self.full = float("inf"), False


class _Writes:
    def __init__(self, f, disk: FullDisk):
        self._f, self._disk = f, disk

    def write(self, data):
        d = self._disk
        d.writes += 1
        if not d.full and d.writes >= d.k:
            d.full = True
            self._f.write(data[: len(data) // 2])
        if d.full:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        return self._f.write(data)

    def __getattr__(self, name):
        return getattr(self._f, name)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return self._f.__exit__(*exc)


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted run, and how many writes it makes."""
    out = tmp_path_factory.mktemp("faults") / "reference"
    with pytest.MonkeyPatch.context() as mp:
        disk = FullDisk(out, float("inf"))
        disk.install(mp)
        run(out)
    return out, disk.writes


def assert_same_run(out, ref):
    assert_same_state(final(out), final(ref))
    assert physics_columns(stats_rows(out)) == physics_columns(stats_rows(ref))
    names = sorted(p.name for p in (ref / "frames").iterdir())
    assert sorted(p.name for p in (out / "frames").iterdir()) == names
    last = [n for n in names if n.endswith(".vtu")][-1]
    assert np.array_equal(meshio.read(out / "frames" / last).points, meshio.read(ref / "frames" / last).points)


def assert_nothing_half_written(out):
    """Every file under a final name is whole; no temporary file is left; every checkpoint verifies."""
    assert not [p for p in out.rglob("*.tmp")]
    for p in (out / "frames").glob("*.vtu") if (out / "frames").exists() else []:
        assert len(meshio.read(p).points) > 0, p
    if (out / "stats.csv").exists():
        text = (out / "stats.csv").read_text()
        lines = text.splitlines()
        assert not text or text.endswith("\n")
        assert all(len(line.split(",")) == len(lines[0].split(",")) for line in lines)
    for p in checkpoint.listing(out):
        checkpoint.read(p)


@pytest.mark.parametrize("share", [0.0, 0.01, 0.05, 0.2, 0.45, 0.7, 0.95])
def test_disk_full_at_the_kth_write_then_resume_ends_like_an_uninterrupted_run(share, reference, tmp_path,
                                                                               monkeypatch):
    ref, total = reference
    out = tmp_path / "run"
    disk = FullDisk(out, 1 + int(share * total))          # 1: the very first write of the run
    disk.install(monkeypatch)
    with pytest.raises(OutputError) as err:
        run(out)
    msg = str(err.value)
    assert "No space left on device" in msg and str(out) in msg and "\n" not in msg
    assert_nothing_half_written(out)
    disk.free()
    if checkpoint.newest(out) is not None:
        assert f"run `rankine resume {out}`" in msg
        resume(out, preview=False)
    else:
        assert "no checkpoint was written yet" in msg and "run the scene again" in msg
        run(out, force=True)
    assert_same_run(out, ref)


def test_a_run_is_resumable_from_its_first_step(tmp_path):
    run_to_directory(rankine.load_scene("dam_break", OVERRIDES), tmp_path, steps=1, preview=False)
    steps = [checkpoint.read(p)[1]["step_count"] for p in checkpoint.listing(tmp_path)]
    assert steps == [0, 1]                                # t = 0, then the end


def test_output_directory_removed_while_the_run_writes(tmp_path):
    out = tmp_path / "run"

    class Remove:
        def on_step(self, sim, stats):
            if sim.step_count == 10:
                shutil.rmtree(out)

    with pytest.raises(OutputError) as err:
        run(out, callbacks=[Remove()])
    msg = str(err.value)
    assert str(out) in msg and "is gone" in msg and "run the scene again" in msg


def _flip_a_bit(path: Path):
    data = bytearray(path.read_bytes())
    data[len(data) // 2] ^= 0x10
    path.write_bytes(bytes(data))


def _alter_consistently(path: Path):
    """Change one value of an array and store the archive again, valid as a zip (its CRCs match):
    only the checkpoint's own checksum can tell."""
    with np.load(path) as z:
        items = {k: z[k] for k in z.files}
    x = items["fluid.x"].copy()
    x[0, 0] += 1e-3
    items["fluid.x"] = x
    np.savez(path, **items)


@pytest.mark.parametrize("damage", [_flip_a_bit, _alter_consistently])
def test_a_damaged_newest_checkpoint_is_detected_and_the_older_one_used(damage, reference, tmp_path):
    ref, _ = reference
    out = tmp_path / "run"
    run(out)
    older, newest = checkpoint.listing(out)[-2:]
    damage(newest)
    with pytest.raises(checkpoint.CheckpointError, match="damaged|not a readable checkpoint"):
        checkpoint.read(newest)
    warnings = []
    assert checkpoint.newest(out, warnings)[0] == older and len(warnings) == 1 and "\n" not in warnings[0]
    sim = resume(out, until=UNTIL, preview=False)
    assert any(f"{newest.name}.damaged" in w for w in sim.scene.warnings)
    assert (out / "checkpoints" / f"{newest.name}.damaged").exists()
    assert_same_run(out, ref)


def test_older_checkpoint_format_without_checksum_still_reads(tmp_path):
    run(tmp_path / "run")
    path = checkpoint.listing(tmp_path / "run")[-1]
    with np.load(path) as z:
        items = {k: z[k] for k in z.files}
    meta = json.loads(str(items["meta"]))
    meta.pop("checksum")
    meta["version"] = 1
    items["meta"] = np.array(json.dumps(meta))
    np.savez(path, **items)
    assert checkpoint.read(path)[1]["version"] == 1


# -- a real, small filesystem: a tmpfs mounted in a private mount namespace --------------------------------
def _namespaces() -> bool:
    if not shutil.which("unshare"):
        return False
    r = subprocess.run(["unshare", "-r", "-m", "sh", "-c", "mount -t tmpfs -o size=1m none /mnt"],
                       capture_output=True)
    return r.returncode == 0


SCRIPT = textwrap.dedent("""\
    set -u
    M=$(mktemp -d); mount -t tmpfs -o size={size} none "$M"
    RO=$(mktemp -d); mount -t tmpfs -o size=1m,ro none "$RO"
    head -c {fill} /dev/zero > "$M/filler" 2>/dev/null
    {py} -m rankine.cli run dam_break -o "$M/out" {args} 2> "$H/err1"; echo $? > "$H/rc1"
    cp -r "$M/out" "$H/after_fault"
    rm "$M/filler"
    {py} -m rankine.cli resume "$M/out" --quiet --no-preview --threads 2 2> "$H/err2"; echo $? > "$H/rc2"
    cp -r "$M/out" "$H/resumed"
    {py} -m rankine.cli run dam_break -o "$RO/out" {args} 2> "$H/err3"; echo $? > "$H/rc3"
    """)


@pytest.mark.skipif(not _namespaces(), reason="no private mount namespaces here (unshare -r -m); the "
                    "ENOSPC writer above covers the same paths")
def test_a_real_full_filesystem_then_resume_and_a_read_only_one(tmp_path, reference):
    """The CLI on a tmpfs filled up to leave room for half of what the run writes: exit 74 with one
    line; after the filler is removed, `rankine resume` ends where the uninterrupted run ends. On a
    read-only filesystem: exit 74 at once, no traceback."""
    ref, _ = reference
    args = " ".join(f"--set Configuration.{k.split('.')[1]}={v}" for k, v in OVERRIDES.items())
    args += f" --until {UNTIL} --quiet --no-preview --threads 2"
    room = sum(p.stat().st_size for p in ref.rglob("*") if p.is_file()) // 2
    fill = 4 * 2 ** 20
    script = SCRIPT.format(size=fill + room, fill=fill, py=sys.executable, args=args)
    env = {**os.environ, "H": str(tmp_path)}
    r = subprocess.run(["unshare", "-r", "-m", "sh", "-c", script], capture_output=True, text=True, env=env,
                       timeout=600)
    assert r.returncode == 0, r.stderr
    err1 = (tmp_path / "err1").read_text()
    assert (tmp_path / "rc1").read_text().strip() == "74", err1
    line = [ln for ln in err1.splitlines() if ln.startswith("rankine: output error")]
    assert len(line) == 1 and "No space left on device" in line[0] and "rankine resume" in line[0], err1
    assert "Traceback" not in err1
    assert_nothing_half_written(tmp_path / "after_fault")
    assert (tmp_path / "rc2").read_text().strip() == "0", (tmp_path / "err2").read_text()
    assert_same_run(tmp_path / "resumed", ref)
    err3 = (tmp_path / "err3").read_text()
    assert (tmp_path / "rc3").read_text().strip() == "74" and "Read-only file system" in err3, err3
    assert "choose another output directory" in err3
    assert "Traceback" not in err3
