"""Test utilities imported by the tests (``from mrs_testing.graph_util import ...``); fixtures live in conftest.py.

pytest.ini puts tests/ on the path (``pythonpath``), so this package imports with ``--import-mode=importlib``
as the pytest documentation recommends for test utility modules.
"""
