"""The per-user cache: what the tools compile or unpack, kept where no other user can write.

The root is ``$TVC_COSIM_CACHE`` if set, else ``$XDG_CACHE_HOME/tvc-cosim``, else
``~/.cache/tvc-cosim``. Every folder of it is created with mode 0700 and refused (one CacheError
naming the path and the fix) when it is not a folder, belongs to another user, is writable by
group or others, or cannot be written. Files are written under a temporary name and renamed
(:func:`publish`), so a reader sees a whole file or none; a compiled library is checked against
the hash recorded beside it before it is handed out, and rebuilt when it does not match.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import secrets
import shutil
import signal
import subprocess
import threading
from collections.abc import Callable, Iterator
from pathlib import Path

from cosim.physics.errors import CosimError

#: The environment variable that moves the cache root.
CACHE_VARIABLE = "TVC_COSIM_CACHE"
#: Suffix of the file beside a cached library that holds the sha256 of its bytes.
HASH_SUFFIX = ".sha256"


class CacheError(CosimError, RuntimeError):
    """A cache folder or file cannot be used safely, or what goes into it cannot be built."""


def cache_root() -> Path:
    """The cache root (created, mode 0700, and checked as :func:`private_dir` says)."""
    if os.environ.get(CACHE_VARIABLE):
        root = Path(os.environ[CACHE_VARIABLE])
    elif os.environ.get("XDG_CACHE_HOME"):
        root = Path(os.environ["XDG_CACHE_HOME"]) / "tvc-cosim"
    else:
        root = Path.home() / ".cache" / "tvc-cosim"
    return _private_folder(root.expanduser().absolute())


def private_dir(*parts: str) -> Path:
    """``cache_root()/parts...``, each level created with mode 0700 and checked: a folder, owned by
    this user, not writable by group or others, writable by this user."""
    folder = cache_root()
    for part in parts:
        if not part or part in (".", "..") or "/" in part:
            raise ValueError(f"a cache folder name must be one plain name, not {part!r}")
        folder = _private_folder(folder / part)
    return folder


def _private_folder(folder: Path) -> Path:
    """``folder`` created with mode 0700 if missing, then checked; CacheError naming it otherwise."""
    fix = f"remove it, or set ${CACHE_VARIABLE} to a folder of your own"
    try:
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        status = folder.stat()
    except (FileExistsError, NotADirectoryError):
        raise CacheError(f"cache folder {folder}: it or a folder above it is a file; {fix}") from None
    except OSError as err:
        raise CacheError(f"cache folder {folder}: cannot create it ({err.strerror}); {fix}") from None
    if status.st_uid != os.getuid():
        raise CacheError(f"cache folder {folder} belongs to uid {status.st_uid}, not to you (uid {os.getuid()}); "
                         f"{fix}")
    if status.st_mode & 0o022:
        raise CacheError(f"cache folder {folder} is writable by group or others (mode {status.st_mode & 0o777:o}); "
                         f"chmod 700 it, or set ${CACHE_VARIABLE} to a folder of your own")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise CacheError(f"cache folder {folder} is not writable; {fix}")
    return folder


def publish(target: Path, write: Callable[[Path], None]) -> Path:
    """``write(path)`` to a temporary name in ``target``'s folder, then rename it to ``target``
    (atomic: a reader sees the old file or the whole new one). The temporary file is removed if
    ``write`` fails."""
    target = Path(target)
    partial = target.with_name(f".{target.name}.{os.getpid()}-{secrets.token_hex(4)}.tmp")
    try:
        write(partial)
        os.replace(partial, target)
    except BaseException:
        partial.unlink(missing_ok=True)
        raise
    return target


_held: dict[Path, list] = {}           # lock file -> [thread lock, depth, open file]
_held_guard = threading.Lock()


@contextlib.contextmanager
def file_lock(path: Path) -> Iterator[None]:
    """Hold an exclusive advisory lock (``flock``) on the file ``path`` (created if missing): other
    processes and threads wait for it; the same thread may take it again (re-entrant)."""
    path = Path(path).absolute()
    with _held_guard:
        entry = _held.setdefault(path, [threading.RLock(), 0, None])
    with entry[0]:
        if entry[1] == 0:
            entry[2] = open(path, "a+b")      # noqa: SIM115 (held across the yield, closed below)
            try:
                fcntl.flock(entry[2], fcntl.LOCK_EX)
            except BaseException:
                entry[2].close()
                raise
        entry[1] += 1
        try:
            yield
        finally:
            entry[1] -= 1
            if entry[1] == 0:
                entry[2].close()              # releases the flock


def compile_library(source: Path, cflags, libs=(), timeout: float = 120.0) -> Path:
    """``source`` compiled by gcc into a shared library in ``private_dir("native")``, named by the
    sha256 of the preprocessed source (so every header it includes counts), the flags and gcc's
    version, and checked against the hash of its bytes
    recorded beside it (a library that does not match, e.g. truncated, is rebuilt).

    Raises
    ------
    CacheError
        If gcc is missing, fails (with its output) or takes more than ``timeout`` seconds, or the
        source cannot be read, or the cache cannot be used.
    """
    source = Path(source)
    compiler = shutil.which("gcc")
    if compiler is None:
        raise CacheError(f"gcc not found on PATH: it compiles {source}; install gcc")
    version = run_compiler([compiler, "--version"], timeout)
    if version.returncode != 0:
        raise CacheError(f"{compiler} --version failed (exit code {version.returncode}): {version.stderr.strip()}")
    if not source.is_file():
        raise CacheError(f"cannot read {source}: no such file")
    preprocessed = run_compiler([compiler, *cflags, "-E", str(source)], timeout)   # every header it includes
    if preprocessed.returncode != 0:
        raise CacheError(f"compiling {source} failed (exit code {preprocessed.returncode}):\n{preprocessed.stderr}")
    digest = hashlib.sha256(preprocessed.stdout.encode())
    digest.update("\0".join((*cflags, *libs, version.stdout)).encode())
    folder = private_dir("native")
    target = folder / f"{source.stem}-{digest.hexdigest()[:16]}.so"
    if _verified(target):
        return target
    with file_lock(folder / f"{target.name}.lock"):
        if not _verified(target):                 # not built by another process while this one waited
            publish(target, lambda partial: _compile(compiler, source, cflags, libs, partial, timeout))
            library_hash = hashlib.sha256(target.read_bytes()).hexdigest()
            publish(_hash_file(target), lambda partial: partial.write_text(library_hash + "\n", encoding="ascii"))
    return target


def _hash_file(library: Path) -> Path:
    return library.with_name(library.name + HASH_SUFFIX)


def _verified(library: Path) -> bool:
    """True if ``library`` exists and its bytes hash to the value recorded beside it."""
    try:
        recorded = _hash_file(library).read_text(encoding="ascii").strip()
        return hashlib.sha256(library.read_bytes()).hexdigest() == recorded
    except (OSError, UnicodeDecodeError):
        return False


def _compile(compiler: str, source: Path, cflags, libs, output: Path, timeout: float) -> None:
    proc = run_compiler([compiler, *cflags, "-o", str(output), str(source), *libs], timeout)
    if proc.returncode != 0:
        raise CacheError(f"compiling {source} failed (exit code {proc.returncode}):\n{proc.stdout}{proc.stderr}")


def run_compiler(command: list[str], timeout: float) -> subprocess.CompletedProcess:
    """Run the compiler ``command`` in a session of its own and return its completed process;
    CacheError if it does not start, or when it (with everything it started) is killed after
    ``timeout`` seconds."""
    try:
        process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                   start_new_session=True)
    except OSError as err:
        raise CacheError(f"cannot run {command[0]}: {err.strerror}") from None
    with process:
        try:
            stdout, stderr = process.communicate(timeout=timeout)
        except BaseException as err:
            os.killpg(process.pid, signal.SIGKILL)
            if isinstance(err, subprocess.TimeoutExpired):
                raise CacheError(f"{Path(command[0]).name} did not finish in {timeout:g} s "
                                 f"({' '.join(command)}); check the compiler {command[0]}") from None
            raise
    return subprocess.CompletedProcess(command, process.returncode, stdout, stderr)
