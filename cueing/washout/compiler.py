"""The system's C compiler and where the libraries it builds are kept.

The toolkit runs without a compiler; with one it builds a few hot loops and interfaces once per
machine (the offline optimum's derivatives and Fatrop interface, the classical washout's spring
and tilt loops, the real-time step's kernels) and keeps them in :func:`compiled_cache_directory`.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path


def c_compiler() -> str | None:
    """The system's C compiler: ``$CC``, else ``gcc`` or ``cc`` on the PATH; None if none."""
    candidates = ([os.environ["CC"]] if os.environ.get("CC") else []) + ["gcc", "cc"]
    return next((path for path in map(shutil.which, candidates) if path), None)


def compiled_cache_directory() -> Path:
    """Where compiled libraries are kept: ``$CUEING_CACHE_DIR``, else
    ``$XDG_CACHE_HOME/cueing/casadi``, else ``~/.cache/cueing/casadi``."""
    if os.environ.get("CUEING_CACHE_DIR"):
        return Path(os.environ["CUEING_CACHE_DIR"])
    base = Path(os.environ["XDG_CACHE_HOME"]) if os.environ.get("XDG_CACHE_HOME") else Path.home() / ".cache"
    return base / "cueing" / "casadi"


def shared_library(source: Path, flags: tuple = ("-O2",), libraries: tuple = ("-lm",), key: bytes = b"",
                   compiler: str | None = "", directory: Path | None = None) -> Path | None:
    """``source`` (one C file) built as a shared library, or None if there is no compiler, the
    build fails or the directory cannot be written.

    Parameters
    ----------
    source : Path
    flags, libraries : tuple of str
        The compiler's options, and what to link (after the source, as ``--as-needed`` wants).
    key : bytes
        What else the library depends on (a version, a header), hashed into its name with the
        source, the compiler and the options, so that a change of any builds a new one.
    compiler : str or None
        The compiler; default :func:`c_compiler`; None: there is none.
    directory : Path, optional
        Where the library is kept; default :func:`compiled_cache_directory`.

    A parallel build of the same library is safe: each writes its own and renames it into place.
    """
    compiler = c_compiler() if compiler == "" else compiler
    if compiler is None:
        return None
    directory = compiled_cache_directory() if directory is None else Path(directory)
    source = Path(source)
    digest = hashlib.sha256(source.read_bytes() + key + compiler.encode()
                            + "\0".join(flags + libraries).encode()).hexdigest()[:24]
    path = directory / f"{source.stem}-{digest}.so"
    try:
        if not path.is_file():
            directory.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(dir=directory) as tmp:
                partial = Path(tmp) / path.name
                command = [compiler, *flags, "-fPIC", "-shared", str(source), *libraries, "-o", str(partial)]
                if subprocess.run(command, capture_output=True).returncode != 0:
                    return None
                os.replace(partial, path)  # atomic: a parallel build loads the whole library or builds its own
    except OSError:  # a cache directory that cannot be written
        return None
    return path
