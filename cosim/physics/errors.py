"""The common base of every tvc-cosim error.

It lives in ``physics``, the bottom layer that imports nothing else of the project, so that
every package (and the code shipped inside the FMUs) can use it. Each domain error also
subclasses the built-in it refines (``ValueError`` for bad input, ``RuntimeError`` for a failed
run), so ``except ValueError`` keeps working; ``except CosimError`` catches all of ours and
nothing else. Messages speak library terms (parameter and variable names, values with units,
files); the command line adds its option names.
"""


class CosimError(Exception):
    """Base class of the tvc-cosim errors."""
