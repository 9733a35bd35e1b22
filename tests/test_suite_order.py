"""The quick suite's order (tests/conftest.py): the longest files first."""
from conftest import LONGEST_FIRST, TESTS


def test_the_longest_files_named_first_exist():
    """A renamed or removed file would leave its slot in LONGEST_FIRST silently empty."""
    missing = [name for name in LONGEST_FIRST if not (TESTS / name).is_file()]
    assert not missing, f"tests/conftest.py LONGEST_FIRST names no such file: {missing}"
    assert len(set(LONGEST_FIRST)) == len(LONGEST_FIRST)
