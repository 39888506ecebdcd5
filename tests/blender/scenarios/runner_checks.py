"""Scenarios that check the runner itself: errors and tracebacks reach pytest."""


def raises(message):
    raise ValueError(message)  # the traceback line test_harness.py looks for


def returns_no_dict():
    return [1]
