"""A graph run's verdict as a test takes it: realtime timing on a slow machine, the twin's form.

A realtime run that missed its rate or answered late (the verdict's ``timing_reasons``) is
degraded, and says so; the machine's speed that hour decides that, not the code. A test
of what the graph does in real time takes such a run as it comes and checks the rest.
"""

EXIT_DEGRADED = 3         # run_cell.py's exit status for a degraded run


def timing_only(report: dict) -> bool:
    """Whether the run is within bounds but for its realtime timing (rate, late commands)."""
    verdict = report['verdict']
    return verdict['verdict'] == 'within_bounds' or (
        verdict['verdict'] == 'degraded' and verdict['reasons'] == verdict['timing_reasons'])


def exited_within_bounds_but_for_timing(returncode: int, report: dict) -> bool:
    """Whether run_cell.py's exit says within bounds, or degraded for its timing only."""
    return timing_only(report) and returncode in (0, EXIT_DEGRADED) and (
        (returncode == 0) == (report['verdict']['verdict'] == 'within_bounds'))


def as_the_twin_says_it(verdict: dict) -> dict:
    """Return a graph run's verdict as the twin gives one: without what only a graph has.

    A lockstep graph's record is whole and it has no realtime timing to judge
    (``incomplete`` None, no ``timing_reasons``), which this checks; the twin's verdict
    (closed_loop.run_scenario) has neither key.
    """
    assert verdict['incomplete'] is None and verdict['timing_reasons'] == [], verdict
    return {key: value for key, value in verdict.items()
            if key not in ('incomplete', 'timing_reasons')}
