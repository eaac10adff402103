"""pytest runs the plunit files too: each `.plt` in a fresh `swipl`, where a warning fails it."""

from __future__ import annotations

import os
import re
import subprocess
from pathlib import Path

import pytest

from roll_exec.prolog import prolog, query_once, swipl_executable


def _swipl() -> str:
    found = swipl_executable()
    if found is None:
        raise pytest.UsageError("swipl not found: run `make test`, which installs SWI-Prolog 9.2")
    return found


def pytest_collect_file(parent: pytest.Collector, file_path: Path) -> pytest.Collector | None:
    if file_path.suffix == ".plt":
        return PlunitFile.from_parent(parent, path=file_path)
    return None


_UNIT = re.compile(r"^:-\s*begin_tests\(\s*([a-z][A-Za-z0-9_]*)", re.MULTILINE)


class PlunitFile(pytest.File):
    """A .plt file: one pytest item per plunit unit."""

    def collect(self):
        units = _UNIT.findall(self.path.read_text())
        if not units:
            raise pytest.UsageError(f"{self.path}: no begin_tests(Unit) found")
        for unit in units:
            yield PlunitUnit.from_parent(self, name=unit)


class PlunitUnit(pytest.Item):
    """One plunit unit, run by `run_tests(Unit)` in a Prolog process of its own."""

    def runtest(self) -> None:
        command = [_swipl(), "--on-error=status", "--on-warning=status", "-g", f"run_tests({self.name})",
                   "-t", "halt", str(self.path)]
        env = {**os.environ, "LANG": "C.UTF-8"}
        result = subprocess.run(command, capture_output=True, text=True, env=env, cwd=self.path.parent,
                                timeout=600, check=False)
        if result.returncode != 0:
            raise PlunitFailure(result.stdout + result.stderr)

    def repr_failure(self, excinfo: pytest.ExceptionInfo[BaseException], style=None) -> str:
        if isinstance(excinfo.value, PlunitFailure):
            return f"plunit failed in {self.path.name}:\n{excinfo.value}"
        return super().repr_failure(excinfo)

    def reportinfo(self):
        return self.path, 0, f"plunit: {self.path.name}:{self.name}"


class PlunitFailure(Exception):
    pass


# -- specs loaded by one test file stay in it --------------------------------------------------

def _loaded_spec_files() -> set[str]:
    if prolog.cache_info().currsize == 0:  # Prolog not started: nothing loaded
        return set()
    return set(query_once("findall(_F, roll_spec:spec_file(_, _F), Fs)")["Fs"])


@pytest.fixture(autouse=True, scope="module")
def _unload_the_specs_a_test_file_loaded():
    """The specs of a process are one namespace (a name is defined in one file only): the
    files a test file loads are unloaded when it ends, so that no other test file meets their
    names."""
    before = _loaded_spec_files()
    yield
    for file in sorted(_loaded_spec_files() - before):
        query_once("roll_spec:unload_spec_file(F)", {"F": file})


# -- a PostgreSQL server for the tests that need one ---------------------------------------------

@pytest.fixture(scope="session")
def postgres_server():
    """A throwaway PostgreSQL cluster (tests/postgres.py), started at the first test that asks."""
    from postgres import PostgresServer

    server = PostgresServer().start()
    try:
        yield server
    finally:
        server.stop()


@pytest.fixture
def postgres_url(postgres_server, request) -> str:
    """A fresh database of the test's own on the session's server."""
    name = re.sub(r"\W", "_", request.node.name.lower())[:50] + f"_{os.getpid()}"
    return postgres_server.create_database(name)
