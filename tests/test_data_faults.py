"""Recording under faults (issue 12): readers beside a writer, full and read-only disks, ownership,
races for the demo number, hostile command lines. Real processes, real files, a real tmpfs."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from data_files import cli, fingerprint, record, tmpfs

from mjteleop.cli import main

READER = textwrap.dedent("""
    import sys, time, h5py
    path, stop, hold = sys.argv[1], sys.argv[2], sys.argv[3] == "hold"
    reads = errors = 0
    first = None
    def read(f):
        names = sorted(f["data"], key=lambda n: int(n[5:]))
        steps = 0
        for name in names[-3:] if not hold else names:
            g = f["data"][name]
            steps += g["actions"][()].shape[0]
            g["states"][()]; g["obs/object"][()]
        assert len(f["mask/train"][()]) + len(f["mask/valid"][()]) == len(names)
        return len(names)
    handle = h5py.File(path, "r") if hold else None
    while True:
        done = __import__("os").path.exists(stop)
        try:
            if hold:
                n = read(handle)
                first = n if first is None else first
                assert n == first, (n, first)
            else:
                with h5py.File(path, "r") as f:
                    read(f)
            reads += 1
        except Exception as exc:
            errors += 1
            if errors <= 3:
                print(type(exc).__name__, str(exc)[:200], file=sys.stderr)
        if done:
            break
    print(reads, errors)
""")


def _reader(path: Path, stop: Path, hold: bool) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-c", READER, str(path), str(stop), "hold" if hold else "loop"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _demos(path: Path) -> list[str]:
    with h5py.File(path, "r") as f:
        return sorted(f["data"], key=lambda n: int(n[5:]))


def test_readers_see_a_consistent_file_while_another_process_appends_50_episodes(tmp_path):
    """Item 1: a reader reopening the file in a loop and one holding it open throughout: no read errors."""
    path, stop = tmp_path / "demos.hdf5", tmp_path / "stop"
    assert record(path, episodes=2) == 0
    readers = [_reader(path, stop, hold=False), _reader(path, stop, hold=True)]
    time.sleep(1.0)  # both have the file open
    writer = cli("lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "50",
                 "--seed", "2", "--out", str(path), timeout=300)
    stop.touch()
    results = [reader.communicate(timeout=60) for reader in readers]
    assert writer.returncode == 0, writer.stderr
    assert "50 episodes written" in writer.stdout
    for out, err in results:
        reads, errors = map(int, out.split())
        assert reads > 20 and errors == 0, err
    assert _demos(path) == [f"demo_{k}" for k in range(1, 53)]
    assert main(["info", str(path), "--check"]) == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos.hdf5", "stop"]


@pytest.fixture
def small_disk(tmp_path):
    """A real 40 MB tmpfs mounted for the test (CI runs as root; failing to mount fails the test)."""
    with tmpfs(tmp_path / "disk", 40) as mount:
        yield mount


def _fill(folder: Path, leave: int) -> None:
    """Write a ballast file so that about ``leave`` bytes stay free."""
    free = shutil.disk_usage(folder).free
    with open(folder / "ballast", "wb") as f:
        f.truncate(0)
        os.posix_fallocate(f.fileno(), 0, max(free - leave, 0))


def test_a_disk_that_fills_during_a_session_stops_it_with_one_line_and_keeps_every_episode(small_disk):
    """Item 2: the free-space check refuses the next episode, exit 2, earlier episodes intact, scratch removed."""
    path = small_disk / "demos.hdf5"
    assert record(path, episodes=2) == 0
    _fill(small_disk, leave=24 * 2**20)
    proc = cli("lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "200", "--seed", "2",
               "--out", str(path), timeout=300)
    assert proc.returncode == 2
    assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("mjteleop: error: ") and "disk full" in proc.stderr
    kept = int(proc.stdout.split(" episodes written")[0].splitlines()[-1])
    assert 2 <= kept < 200
    assert f"the file holds {2 + kept} episodes, all intact" in proc.stderr
    assert _demos(path) == [f"demo_{k}" for k in range(1, 3 + kept)]
    assert main(["info", str(path), "--check"]) == 0
    assert sorted(p.name for p in small_disk.iterdir()) == ["ballast", "demos.hdf5"]  # no scratch copy, no lock
    # a rerun says so before its first episode, and changes nothing
    before = fingerprint(path)
    proc = cli("lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "1", "--out", str(path))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "disk full" in proc.stderr
    assert "episode 0" not in proc.stdout and fingerprint(path) == before


def test_hdf5_never_sees_a_full_disk_mid_write(small_disk):
    """Item 2: an edit that fits the scratch copy but not the previous version too fails as one
    DiskFullError, never inside libhdf5 (which crashed the process, exit 139)."""
    script = textwrap.dedent("""
        import sys, numpy as np
        from mjteleop.data.atomic import AtomicFile, DiskFullError
        writer = AtomicFile(sys.argv[1])
        writer.create(lambda f: f.create_dataset("a", data=np.zeros(1000)))
        writer.mirror()
        big = np.random.default_rng(0).random(3_500_000)  # 28 MB of a 40 MB disk
        try:
            writer.apply(lambda f: f.create_dataset("b", data=big, fletcher32=True), size=big.nbytes + 256 * 1024)
        except DiskFullError as exc:
            print(exc)
        writer.close()
    """)
    path = small_disk / "x.hdf5"
    proc = subprocess.run([sys.executable, "-c", script, str(path)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "disk full" in proc.stdout and proc.stderr == ""
    with h5py.File(path, "r") as f:
        assert list(f) == ["a"]
    assert sorted(p.name for p in small_disk.iterdir()) == ["x.hdf5"]

    # the reservation itself, which guards the write when the disk fills between check and write
    from mjteleop.data.atomic import DiskFullError, FileSystem

    size = path.stat().st_size
    with pytest.raises(DiskFullError, match="disk full"):
        FileSystem().reserve(path, 64 * 2**20, path)
    assert path.stat().st_size == size


APPEND = ["lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "1"]


def test_a_read_only_file_is_refused_before_the_first_episode(tmp_path):
    """Item 3: mode 0444 (even for root) and a read-only filesystem."""
    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=1) == 0
    path.chmod(0o444)
    before = fingerprint(path)
    proc = cli(*APPEND, "--out", str(path))
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "is read-only (mode 444)" in proc.stderr
    assert "episode 0" not in proc.stdout and fingerprint(path) == before
    mount = tmp_path / "ro"
    mount.mkdir()
    assert subprocess.run(["mount", "-t", "tmpfs", "-o", "size=8m", "tmpfs", str(mount)]).returncode == 0, "cannot mount"
    try:
        shutil.copy(path, mount / "demos.hdf5")
        assert subprocess.run(["mount", "-o", "remount,ro", str(mount)]).returncode == 0
        proc = cli(*APPEND, "--out", str(mount / "demos.hdf5"))
        assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "Read-only file system" in proc.stderr
        assert "episode 0" not in proc.stdout
    finally:
        subprocess.run(["umount", str(mount)], check=True)


def test_an_append_keeps_owner_group_and_mode_and_hard_links_keep_their_version(tmp_path):
    """Item 4: nobody:nogroup 640 stays so; a hard link (another name of the old version) keeps reading it."""
    import grp
    import pwd

    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=1) == 0
    uid, gid = pwd.getpwnam("nobody").pw_uid, grp.getgrnam("nogroup").gr_gid
    os.chown(path, uid, gid)
    path.chmod(0o640)
    link = tmp_path / "link.hdf5"
    os.link(path, link)
    assert record(path, episodes=2, seed=5) == 0
    stat = path.stat()
    assert (stat.st_uid, stat.st_gid, stat.st_mode & 0o7777) == (uid, gid, 0o640)
    assert _demos(path) == ["demo_1", "demo_2", "demo_3"]
    assert _demos(link) == ["demo_1"]  # documented: a hard link is a snapshot of the version it named


def test_two_sessions_racing_for_one_file_never_clash(tmp_path):
    """Item 9: the lock is taken before the next demo number is read; the loser says so in one line."""
    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=1) == 0
    outcomes = []
    for trial in range(4):
        procs = [subprocess.Popen([sys.executable, "-m", "mjteleop", *APPEND, "--seed", str(10 * trial + k), "--out", str(path)],
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for k in range(2)]
        for proc in procs:
            out, err = proc.communicate(timeout=120)
            outcomes.append(proc.returncode)
            if proc.returncode:
                assert proc.returncode == 2 and err == f"mjteleop: error: {path}: another process is writing this file\n"
            else:
                assert err == ""
    assert set(outcomes) <= {0, 2}
    kept = 1 + outcomes.count(0)
    assert _demos(path) == [f"demo_{k}" for k in range(1, kept + 1)]
    assert main(["info", str(path), "--check"]) == 0


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["--episodes", "0"], "--episodes: expected a positive integer, not '0'"),
        (["--episodes", "-1"], "--episodes: expected a positive integer, not '-1'"),
        (["--seed", "-1"], "--seed: expected an integer from 0 to 4294967295, not '-1'"),
        (["--seed", "18446744073709551616"], "--seed: expected an integer from 0 to 4294967295"),
        (["--cameras", "agentview,agentview"], "--cameras names agentview more than once"),
        (["--pos-sensitivity", "nan"], "--pos-sensitivity: expected a finite number of at least 0, not 'nan'"),
        (["--rot-sensitivity", "inf"], "--rot-sensitivity: expected a finite number of at least 0, not 'inf'"),
    ],
)
def test_bad_command_lines_are_refused_before_anything_is_recorded(tmp_path, capsys, args, needle):
    """Item 6: one line, exit 2, no file."""
    path = tmp_path / "x.hdf5"
    assert main(["lift", "--device", "scripted", "--render", "none", "--max-fr", "0", "--episodes", "1",
                 "--out", str(path), *args]) == 2
    captured = capsys.readouterr()
    assert captured.err.count("\n") == 1 and needle in captured.err, captured.err
    assert not path.exists() and "episode 0" not in captured.out


def test_robot_xml_of_a_folder_gives_only_our_line(tmp_path):
    """Item 6: MuJoCo's own "WARNING: Must provide extension" line no longer comes first."""
    proc = cli("lift", "--device", "scripted", "--render", "none", "--episodes", "1", "--robot-xml", str(tmp_path), "--ee-site", "tcp")
    assert proc.returncode == 2
    assert proc.stdout == "" and proc.stderr == f"mjteleop: error: {tmp_path}: is a folder, not an MJCF file\n"


def test_hostile_mapping_files_give_one_line(tmp_path):
    """Item 5: non-UTF-8 TOML, JSON nested 100,000 deep, and a mapping given to a device that has none."""
    not_utf8, deep, malformed = tmp_path / "pad.toml", tmp_path / "deep.json", tmp_path / "broken.toml"
    not_utf8.write_bytes(b'[axes]\nx = "\xff\xfe"\n')
    deep.write_text("[" * 100_000 + "]" * 100_000)
    malformed.write_text("{not toml")
    cases = [
        ("keyboard", not_utf8, "pad.toml: not UTF-8 text"),
        ("keyboard", deep, "deep.json: nested too deeply to be a mapping"),
        ("scripted", malformed, "--mapping applies to --device xbox, gamepad, keyboard, not scripted"),
    ]
    for device, mapping, needle in cases:
        proc = cli("lift", "--device", device, "--render", "none", "--episodes", "1", "--mapping", str(mapping))
        assert proc.returncode == 2, proc.stderr
        assert proc.stderr.count("\n") == 1 and needle in proc.stderr and "Traceback" not in proc.stderr, proc.stderr


def test_a_file_changed_after_its_session_is_checked_in_full_before_appending(tmp_path, capsys):
    """The writer stamps the version it verified and wrote; any later change (here NaN written in
    place with h5py) voids the stamp, so the next append runs every check again."""
    from mjteleop.data.check import is_checked

    path = tmp_path / "demos.hdf5"
    assert record(path, episodes=1) == 0
    assert is_checked(path)
    with h5py.File(path, "a") as f:
        f["data/demo_1/actions"][0, 0] = np.nan
    assert not is_checked(path)
    before = fingerprint(path)
    capsys.readouterr()
    assert record(path, episodes=1) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "demo_1/actions has 1 values that are NaN or infinite" in err
    assert fingerprint(path) == before
