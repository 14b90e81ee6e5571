"""Runs the Python module's pytest tests (tests/python/test_*.py) for ctest.

Exit 77 (ctest's SKIP_RETURN_CODE) with one line saying why when the module was not built
(pybind11 or the Python headers missing) or NumPy, SciPy or pytest are missing; scripts/setup.sh
installs them all, so on CI the tests run.

usage: run_tests.py MODULE_DIR BIN_DIR SOURCE_DIR
"""
import importlib.util
import os
import sys


def main():
    module_dir, bin_dir, source_dir = sys.argv[1:4]
    for name in ("numpy", "scipy", "pytest"):
        if importlib.util.find_spec(name) is None:
            print(f"skipped: python3-{name} is not installed (scripts/setup.sh installs it)")
            return 77
    sys.path.insert(0, module_dir)
    if importlib.util.find_spec("pendulum_tuner") is None:
        print("skipped: the pendulum_tuner module was not built (pybind11-dev or python3-dev missing)")
        return 77
    os.environ["PENDULUM_TUNER_BIN"] = bin_dir
    os.environ["PENDULUM_TUNER_SOURCE"] = source_dir
    os.environ["PYTHONPATH"] = module_dir + os.pathsep + os.environ.get("PYTHONPATH", "")
    import pytest

    here = os.path.dirname(os.path.abspath(__file__))
    return pytest.main(["-q", "-p", "no:cacheprovider", here])


if __name__ == "__main__":
    sys.exit(main())
