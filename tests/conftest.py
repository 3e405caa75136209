"""Shared helpers: build systems from inline model text."""

from __future__ import annotations

import signal
import textwrap

import pytest
import sympy

from ehspcs_sym.model.format import parse_model
from ehspcs_sym.pipeline import compile_graph
from ehspcs_sym.statespace import linearise


def pytest_configure(config):
    """Ctrl-C as at an interactive prompt: a job started in the background (``pytest &``) inherits SIGINT
    ignored, which the tool keeps on purpose (:mod:`ehspcs_sym.console`), and the tests of its Ctrl-C
    handling, in this process and in the commands it starts, would then have nothing to test."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def compile_text(text: str):
    """Parse inline model text (dedented) and derive its system."""
    return compile_graph(parse_model(textwrap.dedent(text), source="test.toml"))


def symbols(names: str):
    """Real sympy symbols, as the library makes them."""
    return sympy.symbols(names, real=True)


def assert_matrix_equal(derived, expected):
    """Symbolic equality: simplify(derived - expected) is the zero matrix."""
    difference = sympy.simplify(sympy.Matrix(derived) - sympy.Matrix(expected))
    assert difference == sympy.zeros(*difference.shape), difference


@pytest.fixture
def compile_model_text():
    return compile_text


@pytest.fixture
def state_space():
    return lambda text, at=None: linearise(compile_text(text), at)


@pytest.fixture(autouse=True, scope="session")
def _private_build_cache(tmp_path_factory):
    """Compiled libraries go to a per-run cache, not the user's."""
    import os

    os.environ["EHSPCS_CACHE"] = str(tmp_path_factory.mktemp("ehspcs_cache"))
