"""The model error sweep's bookkeeping: which runs, and what the table concludes from them."""

from dualarm_sim.model_error_sweep import (
    SweepRun,
    caption,
    jobs,
    largest_unmoved,
    largest_within,
    table,
)

SPREADS = (0.0, 0.1, 0.2)


def run(spread, seed, eps, verdict='within_bounds', strategy='force_compensation'):
    return SweepRun('paper_section4', strategy, spread, seed, 3.9, eps, 0.5, verdict)


def test_spread_zero_is_run_once_whatever_the_seeds():
    runs = jobs(['paper_section4'], ['none', 'load_estimation'], SPREADS, [0, 1, 2])
    assert len(runs) == 2 * (1 + 2 * 3)
    assert [r for r in runs if r[2] == 0.0] == [('paper_section4', 'none', 0.0, 0),
                                                ('paper_section4', 'load_estimation', 0.0, 0)]


def test_within_bounds_ends_at_the_first_spread_with_a_run_out_of_them():
    runs = [run(0.0, 0, 0.5), run(0.1, 0, 0.6), run(0.1, 1, 0.7),
            run(0.2, 0, 0.8), run(0.2, 1, 1.3, 'degraded')]
    assert largest_within(runs, SPREADS) == 0.1
    assert largest_within(runs[:1] + [run(0.1, 0, 1.5, 'degraded')] + runs[3:4],
                          SPREADS) == 0.0
    assert largest_within([run(0.0, 0, 2.0, 'degraded')] + runs[1:], SPREADS) is None


def test_eps_unmoved_is_within_its_tolerance_of_the_urdf_plant():
    runs = [run(0.0, 0, 2.0), run(0.1, 0, 2.19), run(0.1, 1, 2.0), run(0.2, 0, 2.3)]
    assert largest_unmoved(runs, SPREADS) == 0.1
    assert largest_unmoved(runs[:1] + runs[3:], SPREADS) == 0.0
    assert largest_unmoved(runs[1:], SPREADS) is None


def test_the_table_has_a_row_per_scenario_and_strategy_and_one_per_strategy():
    runs = [run(0.0, 0, 0.5), run(0.1, 0, 0.6), run(0.1, 1, 2.0, 'protective_stop'),
            run(0.0, 0, 2.0, 'degraded', 'none'), run(0.1, 0, 2.0, 'degraded', 'none'),
            run(0.1, 1, 2.1, 'degraded', 'none')]
    text = table(runs, (0.0, 0.1))
    assert text.startswith(caption(runs))
    assert 'model_error_seed 0-1 (2 seeds)' in text
    rows = [line for line in text.splitlines() if line.startswith('| ')]
    assert rows[1] == ('| paper_section4 | force_compensation | 0.50; 0.50; 1/1 | '
                       '2.00; 0.50; 1/2 (1 stopped) | 0 | 0 |')
    assert rows[2] == ('| paper_section4 | none | 2.00; 0.50; 0/1 | 2.10; 0.50; 0/2 | '
                       'not at 0 | 0.1 |')
    assert rows[4] == ('| force_compensation | 0.50; 0.50; 1/1 | 2.00; 0.50; 1/2 (1 stopped) '
                       '| 0 (paper_section4) | 0 |')
    assert rows[5].endswith('| not at 0 in any scenario | 0.1 |')
