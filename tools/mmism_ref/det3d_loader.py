"""Lazy access to the 3D branch (det3d.py, written separately): None while it does not exist.
If the file exists but fails to import, the error propagates (a broken det3d must not look like
an absent one)."""
import importlib
import importlib.util


def load_det3d():
    if importlib.util.find_spec("mmism_ref.det3d") is None:
        return None
    return importlib.import_module("mmism_ref.det3d")
