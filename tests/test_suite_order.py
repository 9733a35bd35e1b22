"""The order the two xdist workers take the test files in (tests/conftest.py)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

HERE = Path(__file__).resolve().parent


def _conftest():
    spec = importlib.util.spec_from_file_location("_suite_conftest", HERE / "conftest.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_long_file_is_a_test_file():
    assert all((HERE / name).is_file() for name in _conftest().LONG_FILES)


def test_the_long_files_come_first_then_the_most_tests_in_their_order():
    class Item:
        def __init__(self, nodeid):
            self.nodeid = nodeid

    conftest = _conftest()
    items = [Item(f"tests/{name}::{test}") for name, test in (
        ("test_a.py", "one"), ("test_b.py", "one"), ("test_b.py", "two"),
        (conftest.LONG_FILES[1], "x"), ("test_c.py", "one"), ("test_b.py", "three"),
        (conftest.LONG_FILES[0], "y"), ("test_c.py", "two"))]
    conftest.pytest_collection_modifyitems(None, items)
    assert [item.nodeid for item in items] == [
        f"tests/{conftest.LONG_FILES[0]}::y", f"tests/{conftest.LONG_FILES[1]}::x",
        "tests/test_b.py::one", "tests/test_b.py::two", "tests/test_b.py::three",
        "tests/test_c.py::one", "tests/test_c.py::two", "tests/test_a.py::one"]
