"""Paths the tests share, from the repository root: the test files live in folders that mirror the packages
(``tests/<package>/<room>/test_*.py``), so none of them finds the root or the data by counting parents."""
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TESTS = ROOT / "tests"
DATA = TESTS / "data"
SYNTHETIC_LEDGER = DATA / "synthetic_ledger.json"
