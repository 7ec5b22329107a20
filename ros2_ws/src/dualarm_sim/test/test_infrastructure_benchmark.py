"""The infrastructure benchmark's arithmetic: which way is better, and the table it writes."""

import math

from dualarm_sim.benchmarks.infrastructure_benchmark import KEEP_GAIN, PIECES, gain, markdown_table


def test_gain_is_above_one_when_the_piece_helps_either_way_a_figure_points():
    assert gain(1.5, 1.0, higher_is_better=True) == 1.5        # a faster real-time factor
    assert gain(0.01, 0.02, higher_is_better=False) == 2.0     # fewer late steps
    assert gain(0.02, 0.01, higher_is_better=False) == 0.5     # more late steps: it hurts
    assert gain(0.0, 0.02, higher_is_better=False) == math.inf
    assert gain(0.0, 0.0, higher_is_better=False) == 1.0
    assert gain(None, 1.0, higher_is_better=True) is None


def test_every_piece_can_be_turned_off_and_has_a_figure_a_user_sees():
    for piece in PIECES:
        assert piece.off_env, piece.name
        assert piece.figures, piece.name
        assert all(f.name.startswith(('lockstep_', 'realtime_')) for f in piece.figures)


def test_the_table_says_whether_each_piece_pays():
    figures = {'a': {'figures': {'x': {'with': 2.0, 'without': 1.0, 'gain': 2.0},
                                 'y': {'with': 1.0, 'without': 1.0, 'gain': 1.0}},
                     'best_gain': 2.0, 'pays': True},
               'b': {'figures': {'x': {'with': 1.0, 'without': 1.0, 'gain': KEEP_GAIN - 0.1}},
                     'best_gain': KEEP_GAIN - 0.1, 'pays': False}}
    lines = markdown_table(figures).splitlines()
    assert lines[2] == '| a | x | 2 | 1 | 2x | yes |'
    assert lines[3] == '|  | y | 1 | 1 | 1x |  |'
    assert lines[4].endswith('| no |')
