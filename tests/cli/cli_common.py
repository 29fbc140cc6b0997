"""The CLI tests' helpers: recorded checks, running the CLI, the final verdict — the shared ones
of tests/common/script_checks.py."""
import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "common"))
from script_checks import FAILURES, check, finish, run  # noqa: E402,F401
