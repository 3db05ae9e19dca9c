"""Tests with a long form: the suite proves a property with the shortest run that proves it
(3 s of a scenario where the long form runs 42 s), and ``make bench`` runs the same tests
again in their long form (``benchmarks/long_forms.py``, which sets :data:`LONG_FORMS`).

Mark such a test ``@long_form`` and take its length from :func:`short_or_long`::

    @long_form
    def test_two_hosts_write_the_same_bytes(...):
        stop_time = short_or_long(3.0, 42.0)
"""

from __future__ import annotations

import os

import pytest

#: Set to 1 to run every ``long_form`` test in its long form.
LONG_FORMS = "COSIM_TESTS_LONG_FORMS"

#: The marker of a test that has a long form (``pytest -m long_form``).
long_form = pytest.mark.long_form


#: The marks of a test (or a parameter of one) whose property the suite proves with another
#: test's shorter run: it runs in the long form only (``make bench``) and is skipped in the
#: suite, saying why.
LONG_FORM_ONLY = (long_form, pytest.mark.skipif(
    os.environ.get(LONG_FORMS) != "1",
    reason="long form only (make bench): the suite proves it with a shorter run of another test"))


def long_form_only(test):
    """Mark ``test`` with :data:`LONG_FORM_ONLY`."""
    for mark in LONG_FORM_ONLY:
        test = mark(test)
    return test


def short_or_long(short, long):
    """``long`` in a long-form run (:data:`LONG_FORMS` is 1), else ``short``."""
    return long if os.environ.get(LONG_FORMS) == "1" else short


#: A scenario's length in the suite's runs of whole scenarios: 3 s, in full (42 s) in the
#: long form.
SCENARIO_STOP_TIME = short_or_long(3.0, 42.0)
