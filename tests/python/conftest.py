"""Shared fixtures: the weights files of tests/model (tools/export.py --random --seed 0), the
`mmism` CLI and a synthetic scene it writes. ctest sets the paths (tests/python/CMakeLists.txt);
by hand: PYTHONPATH=build/python:tools:weights_format python3 -m pytest tests/python after
`ctest -R golden_model_weights` in build/."""
import os
import subprocess

import pytest

ROOT = os.path.abspath(os.path.join(os.path.dirname(__file__), "..", ".."))
BUILD = os.path.join(ROOT, "build")


def _env(name, default):
    return os.environ.get(name, default)


@pytest.fixture(scope="session")
def weights_dir():
    d = _env("MMISM_WEIGHTS_DIR", os.path.join(BUILD, "golden", "model_weights"))
    assert os.path.isfile(os.path.join(d, "random.safetensors")), f"{d}: run the golden_model_weights test first"
    return d


@pytest.fixture(scope="session")
def weights(weights_dir):
    return os.path.join(weights_dir, "random.safetensors")


@pytest.fixture(scope="session")
def depth_only(weights_dir):
    return os.path.join(weights_dir, "depth_only.safetensors")


@pytest.fixture(scope="session")
def cli():
    return _env("MMISM_CLI", os.path.join(BUILD, "mmism"))


@pytest.fixture(scope="session")
def work(tmp_path_factory):
    w = os.environ.get("MMISM_TEST_WORK")
    if not w:
        return str(tmp_path_factory.mktemp("mmism_python"))
    os.makedirs(w, exist_ok=True)
    return w


@pytest.fixture(scope="session")
def model(weights):
    import mmism
    return mmism.Model(weights, threads=2)


@pytest.fixture(scope="session")
def scene(cli, work):
    """One synthetic scene with 3 frames (depth, pose, annotation): its folder."""
    root = os.path.join(work, "scenes")
    if not os.path.isdir(root):
        subprocess.run([cli, "synth", "--out", root, "--scenes", "1", "--frames", "3", "--seed", "5"],
                       check=True, stdout=subprocess.DEVNULL)
    dirs = sorted(os.path.join(root, d) for d in os.listdir(root) if os.path.isdir(os.path.join(root, d)))
    assert len(dirs) == 1
    return dirs[0]
