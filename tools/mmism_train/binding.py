"""Imports a submodule of the mmism Python binding (the C++ library's point ops and the
trainer's fused losses) from $MMISM_POINT_OPS_PATH, default build/python of this checkout.
Absent or broken, the caller falls back to its torch code: say so once, on stderr."""
import importlib
import os
import sys


def import_binding(name, fallback, quiet=False):
    """-> the module `mmism.<name>`, or None (after one stderr line naming `fallback`)."""
    path = os.environ.get("MMISM_POINT_OPS_PATH") or os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "..", "..", "build", "python")
    if os.path.isdir(path) and path not in sys.path:
        sys.path.insert(0, path)
    try:
        return importlib.import_module(f"mmism.{name}")
    except Exception as e:  # noqa: BLE001 - any import failure means: use the torch code
        if not quiet:
            print(f"mmism_train: mmism.{name} not importable ({type(e).__name__}: {e}); "
                  f"using {fallback}", file=sys.stderr)
        return None
