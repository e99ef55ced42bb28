"""The private cache (``cosim.tools.cache``): folders no other user can write, files renamed into
place, compiled libraries checked by hash before use, and a compiler that fails or hangs stopped
with one clear error. The hostile cases run ``tvc-cosim build``/``run`` as a user does."""

import ctypes
import os
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from cosim.tools.cache import CACHE_VARIABLE, HASH_SUFFIX, CacheError, cache_root, compile_library, private_dir, publish

SOURCE = "int tvc_answer(void) { return 42; }\n"
FLAGS = ("-O2", "-fPIC", "-shared")
needs_root = pytest.mark.skipif(os.getuid() != 0, reason="giving a folder to another user needs root")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    """A cache root of this test's own, named by $TVC_COSIM_CACHE."""
    root = tmp_path / "cache"
    monkeypatch.setenv(CACHE_VARIABLE, str(root))
    return root


@pytest.fixture
def source(tmp_path):
    path = tmp_path / "answer.c"
    path.write_text(SOURCE)
    return path


def fake_gcc(folder: Path, body: str) -> Path:
    """A ``gcc`` shell script running ``body``, in ``folder`` (to be put first on PATH)."""
    folder.mkdir(exist_ok=True)
    script = folder / "gcc"
    script.write_text("#!/bin/sh\n" + body + "\n")
    script.chmod(0o755)
    return folder


def answer(library: Path) -> int:
    return ctypes.CDLL(str(library)).tvc_answer()


def test_the_root_follows_the_variables_and_is_private(tmp_path, monkeypatch):
    monkeypatch.delenv(CACHE_VARIABLE, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_root() == tmp_path / "xdg" / "tvc-cosim"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache_root() == tmp_path / "home" / ".cache" / "tvc-cosim"
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "mine"))
    native = private_dir("native")
    assert native == tmp_path / "mine" / "native"
    assert (tmp_path / "mine").stat().st_mode & 0o777 == 0o700 and native.stat().st_mode & 0o777 == 0o700


@needs_root
def test_a_root_of_another_user_is_refused(cache):
    cache.mkdir(mode=0o700)
    os.chown(cache, 65534, 65534)
    with pytest.raises(CacheError, match=rf"cache folder {cache} belongs to uid 65534, not to you .*{CACHE_VARIABLE}"):
        cache_root()


@needs_root
def test_a_sub_folder_of_another_user_is_refused(cache):
    (cache / "native").mkdir(parents=True, mode=0o700)
    os.chown(cache / "native", 65534, 65534)
    with pytest.raises(CacheError, match=rf"cache folder {cache / 'native'} belongs to uid 65534"):
        private_dir("native")


def test_a_group_writable_root_is_refused(cache):
    cache.mkdir()
    cache.chmod(0o770)
    with pytest.raises(CacheError, match=rf"cache folder {cache} is writable by group or others \(mode 770\); chmod"):
        cache_root()


def test_a_file_as_root_is_one_clear_error(cache):
    cache.write_text("not a folder")
    with pytest.raises(CacheError, match=rf"cache folder {cache}: it or a folder above it is a file; remove it"):
        cache_root()


def test_a_root_that_cannot_be_created_is_one_clear_error(tmp_path, monkeypatch):
    (tmp_path / "plain").write_text("")
    monkeypatch.setenv(CACHE_VARIABLE, str(tmp_path / "plain" / "sub"))     # unwritable even for root
    with pytest.raises(CacheError, match=r"cache folder .*plain/sub: it or a folder above it is a file"):
        private_dir("native")


def test_a_sub_folder_name_is_one_plain_name(cache):
    with pytest.raises(ValueError, match="one plain name"):
        private_dir("..")


def test_publish_renames_a_whole_file_and_leaves_nothing_when_writing_fails(tmp_path):
    target = tmp_path / "out.txt"
    target.write_text("old")

    def broken(partial: Path) -> None:
        partial.write_text("half")
        raise OSError("disk full")

    with pytest.raises(OSError, match="disk full"):
        publish(target, broken)
    assert target.read_text() == "old" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]
    assert publish(target, lambda partial: partial.write_text("new")) == target
    assert target.read_text() == "new" and sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def test_a_library_is_compiled_once_and_recorded_by_hash(cache, source):
    library = compile_library(source, FLAGS)
    assert library.parent == cache / "native" and answer(library) == 42
    assert library.with_name(library.name + HASH_SUFFIX).is_file()
    built = library.stat().st_mtime_ns
    assert compile_library(source, FLAGS) == library and library.stat().st_mtime_ns == built
    assert compile_library(source, (*FLAGS, "-g")) != library          # other flags, another library


@pytest.mark.parametrize("damage", ["truncated", "replaced"])
def test_a_damaged_cached_library_is_rebuilt(cache, source, damage):
    library = compile_library(source, FLAGS)
    good = library.read_bytes()
    library.write_bytes(good[:len(good) // 3] if damage == "truncated" else good[::-1])
    assert compile_library(source, FLAGS) == library
    assert library.read_bytes() == good
    loaded = subprocess.run([sys.executable, "-c", f"import ctypes; print(ctypes.CDLL({str(library)!r}).tvc_answer())"],
                            capture_output=True, text=True, timeout=60)
    assert loaded.returncode == 0 and loaded.stdout.strip() == "42", loaded.stderr


def running(pid: int) -> bool:
    """True if process ``pid`` exists and is not a zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except FileNotFoundError:
        return False


def test_a_changed_header_makes_a_new_library(cache, tmp_path):
    """The library is named by the preprocessed source: a header it includes counts too."""
    (tmp_path / "answer.h").write_text("#define ANSWER 42\n")
    source = tmp_path / "with_header.c"
    source.write_text('#include "answer.h"\nint tvc_answer(void) { return ANSWER; }\n')
    flags = (*FLAGS, f"-I{tmp_path}")
    first = compile_library(source, flags)
    (tmp_path / "answer.h").write_text("#define ANSWER 43\n")
    second = compile_library(source, flags)
    assert first != second and answer(second) == 43


def test_a_hanging_gcc_times_out_and_is_killed(cache, source, tmp_path, monkeypatch):
    pid_file = tmp_path / "sleep.pid"
    bin_dir = fake_gcc(tmp_path / "bin", f"sleep 1000 & echo $! > {pid_file}; wait")
    monkeypatch.setenv("PATH", f"{bin_dir}:{os.environ['PATH']}")
    began = time.monotonic()
    with pytest.raises(CacheError, match=r"gcc did not finish in 0\.5 s .*check the compiler"):
        compile_library(source, FLAGS, timeout=0.5)
    assert time.monotonic() - began < 10
    time.sleep(0.2)
    assert not running(int(pid_file.read_text()))           # what the compiler started was killed too


def test_a_failing_gcc_gives_its_output(cache, tmp_path):
    broken = tmp_path / "broken.c"
    broken.write_text("int f(void) { return ; }\nint g(void) { return 1 + ; }\n")
    with pytest.raises(CacheError, match=r"(?s)compiling .*broken\.c failed \(exit code 1\).*error: expected expr"):
        compile_library(broken, FLAGS)
    assert [p.suffix for p in (cache / "native").iterdir() if p.name.startswith("broken")] == [".lock"]  # no library


def test_an_unreadable_source_and_a_missing_gcc(cache, source, tmp_path, monkeypatch):
    with pytest.raises(CacheError, match=r"cannot read .*missing\.c"):
        compile_library(tmp_path / "missing.c", FLAGS)
    monkeypatch.setenv("PATH", str(tmp_path / "empty"))
    with pytest.raises(CacheError, match=r"gcc not found on PATH: it compiles .*answer\.c; install gcc"):
        compile_library(source, FLAGS)


def test_two_processes_compiling_at_once_both_get_a_good_library(cache, source):
    code = textwrap.dedent(f"""
        import ctypes, sys
        from cosim.tools.cache import compile_library
        library = compile_library(sys.argv[1], {FLAGS!r})
        print(library, ctypes.CDLL(str(library)).tvc_answer())
    """)
    processes = [subprocess.Popen([sys.executable, "-c", code, str(source)], stdout=subprocess.PIPE,
                                  stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outputs = [process.communicate(timeout=120) for process in processes]
    assert [process.returncode for process in processes] == [0, 0], outputs
    (library,) = {out.split()[0] for out, _ in outputs}
    assert all(out.split()[1] == "42" for out, _ in outputs)
    assert sorted(p.name for p in Path(library).parent.iterdir()) == \
        sorted([Path(library).name, Path(library).name + HASH_SUFFIX, Path(library).name + ".lock"])


# -- hostile: the commands with a cache that cannot be used --------------------------------------

def _other_uid(root: Path) -> None:
    root.mkdir()
    os.chown(root, 65534, 65534)


CACHES = {
    "a file": (lambda root: root.write_text(""), "it or a folder above it is a file"),
    "below a file": (lambda root: root.parent.write_text(""), "it or a folder above it is a file"),
    "group-writable": (lambda root: (root.mkdir(), root.chmod(0o775)), "is writable by group or others"),
    "another user's": (_other_uid, "belongs to uid 65534"),
}
COMMANDS = {"build": ["build", "--out", "OUT"], "run": ["run", "--stop", "0.01"]}


@pytest.mark.parametrize("command", COMMANDS)
@pytest.mark.parametrize("kind", CACHES)
def test_the_commands_refuse_a_cache_they_cannot_trust(tmp_path, kind, command):
    if kind == "another user's" and os.getuid() != 0:
        pytest.skip("giving a folder to another user needs root")
    make, problem = CACHES[kind]
    root = tmp_path / ("plain/sub" if kind == "below a file" else "cache")
    make(root)
    env = {**os.environ, CACHE_VARIABLE: str(root)}
    args = [str(tmp_path / "out") if arg == "OUT" else arg for arg in COMMANDS[command]]
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", *args], capture_output=True, text=True, env=env,
                          cwd=tmp_path, timeout=300)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    (line,) = proc.stderr.splitlines()
    assert line.startswith("error: the FMU launcher: cache folder ") and problem in line and str(root) in line
    assert CACHE_VARIABLE in line or "chmod 700" in line
    assert not list((tmp_path / "out").glob("*.fmu")) and not list((tmp_path / "build").glob("*.fmu"))


def test_build_with_a_failing_gcc_says_why(tmp_path):
    bin_dir = fake_gcc(tmp_path / "bin", 'case "$1" in --version) echo "gcc 0";; *) echo "cc1: out of memory" >&2; '
                                         'exit 4;; esac')
    env = {**os.environ, CACHE_VARIABLE: str(tmp_path / "cache"), "PATH": f"{bin_dir}:{os.environ['PATH']}"}
    proc = subprocess.run([sys.executable, "-m", "cosim.cli", "build", "--out", str(tmp_path / "out")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    (line,) = proc.stderr.splitlines()
    assert line.startswith("error: the FMU launcher: compiling ") and "tvc_launcher.c failed (exit code 4)" in line
    assert "cc1: out of memory" in line
