"""Test-run settings shared by every test module."""


def pytest_configure(config):
    """Each xdist worker runs the numba core on one thread: the two workers
    already keep the two cores busy, and most tests are runs too small for
    a parallel region to pay for its start (tests that set --threads still
    choose their own)."""
    if hasattr(config, "workerinput"):
        import numba

        numba.set_num_threads(1)


def pytest_collection_modifyitems(config, items):
    """The quick validation cases (up to a minute each) first, the many
    short tests after them: two workers then finish together instead of one
    running the last long case while the other idles."""
    items.sort(key=lambda item: "test_quick_case_meets_its_tolerances" not in item.nodeid)
