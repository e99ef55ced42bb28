"""ecospy without a system package: its binaries need oneTBB's ``libtbb.so.12``, which the ``tbb``
wheel (in the ``test`` extra) installs; :func:`load_ecospy` loads that library before ecospy."""

import inspect


def load_ecospy():
    """The ecospy module, imported after ``libtbb.so.12`` of the tbb wheel is loaded (RTLD_GLOBAL,
    so that the dynamic linker finds it by its soname when ecospy's binaries ask for it)."""
    import ctypes
    from importlib.metadata import files

    (library,) = [file.locate() for file in files("tbb") or () if file.name == "libtbb.so.12"]
    ctypes.CDLL(str(library), mode=ctypes.RTLD_GLOBAL)
    import ecospy

    return ecospy


#: Python source that defines :func:`load_ecospy`, for code run in a fresh interpreter (``run_isolated``).
LOAD_ECOSPY_SOURCE = inspect.getsource(load_ecospy)
