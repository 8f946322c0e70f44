"""What the tests share: paths, servers in subprocesses, databases, clips, and the steps a
participant takes through the API or in Chromium.

Test modules import from here (`from helpers.servers import LiveServer`), never from one
another or from conftest.py; conftest.py holds the fixtures and imports from here too.
pyproject.toml puts tests/ on the path (`pythonpath`), which makes this package `helpers`.
"""
