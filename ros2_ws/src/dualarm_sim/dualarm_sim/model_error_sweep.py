"""How much model error each strategy takes: scenarios x strategies x spreads x seeds, one table.

Each run is :func:`dualarm_sim.closed_loop.run_scenario` in lockstep (as the comparison's
runs, :mod:`dualarm_sim.comparison`) with the plant's ``model_error`` (spread) and
``model_error_seed`` set: the plant's links differ from the URDF every controller, the
supervisor and the estimator use (dualarm_sim/model_error.py). A spread of 0 is the
URDF's plant, one run whatever the seed. ``scripts/model_error_sweep.py`` runs it and
writes the table into docs/strategies.md.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from typing import Any

from dualarm_sim.closed_loop import run_scenario, scenario_values

SCENARIOS = ('paper_section4', 'lift_and_carry', 'ur5_pair')
SPREADS = (0.0, 0.1, 0.2, 0.3, 0.5)
SEEDS = (0, 1, 2)
EPS_TOLERANCE = 0.1      # eps is 'unmoved' while within this fraction of the URDF plant's


@dataclass(frozen=True)
class SweepRun:
    """One scenario under one strategy with one model error (units in the names)."""

    scenario: str
    strategy: str
    spread: float
    seed: int
    duration_s: float
    eps_max_delta: float
    leader_ratio_max: float
    verdict: str

    def as_dict(self) -> dict[str, Any]:
        """Return the run as JSON-ready data."""
        return asdict(self)


def jobs(scenarios: Sequence[str], strategies: Sequence[str], spreads: Sequence[float],
         seeds: Sequence[int]) -> list[tuple[str, str, float, int]]:
    """Return the (scenario, strategy, spread, seed) runs of a sweep: spread 0 once."""
    return [(scenario, strategy, spread, seed)
            for scenario in scenarios for strategy in strategies for spread in spreads
            for seed in (seeds[:1] if spread == 0 else seeds)]


def run_one(scenario: str, strategy: str, spread: float, seed: int, path) -> SweepRun:
    """Run ``scenario`` (its file at ``path``) under ``strategy`` with this model error."""
    values = scenario_values(path)
    values['plant_simulator'] = {**values['plant_simulator'], 'model_error': float(spread),
                                 'model_error_seed': int(seed)}
    summary = run_scenario(values, strategy=strategy)
    verdict = summary['verdict']
    return SweepRun(scenario, strategy, float(spread), int(seed),
                    summary['steps'] * summary['control_period'],
                    float(verdict['eps_max_in_delta']),
                    float(summary['leader_torque_over_limit_max']), verdict['verdict'])


def sweep(runs: Sequence[tuple[str, str, float, int]], path_of: Callable[[str], Any],
          on_run: Callable[[SweepRun], None] | None = None) -> list[SweepRun]:
    """Run every job of ``runs`` one after the other; ``on_run`` sees each as it ends."""
    results = []
    for scenario, strategy, spread, seed in runs:
        result = run_one(scenario, strategy, spread, seed, path_of(scenario))
        if on_run is not None:
            on_run(result)
        results.append(result)
    return results


def _cell(runs: Sequence[SweepRun]) -> str:
    """Return one spread's worst eps / delta and torque / limit, the runs within bounds."""
    within = sum(r.verdict == 'within_bounds' for r in runs)
    stops = sum(r.verdict == 'protective_stop' for r in runs)
    text = (f'{max(r.eps_max_delta for r in runs):.2f}; '
            f'{max(r.leader_ratio_max for r in runs):.2f}; {within}/{len(runs)}')
    return text + (f' ({stops} stopped)' if stops else '')


def largest_within(runs: Sequence[SweepRun], spreads: Sequence[float]) -> float | None:
    """Return the largest spread up to which every run of ``runs`` is within bounds.

    Spreads in ``spreads`` order: the first spread with a run out of bounds ends it. None
    when not even the first is.
    """
    largest = None
    for spread in spreads:
        these = [r for r in runs if r.spread == spread]
        if not these or any(r.verdict != 'within_bounds' for r in these):
            break
        largest = spread
    return largest


def largest_unmoved(runs: Sequence[SweepRun], spreads: Sequence[float]) -> float | None:
    """Return the largest spread up to which eps stays within EPS_TOLERANCE of spread 0's.

    The worst eps max of each spread against the first spread's (the URDF's plant), in
    ``spreads`` order; None when the first spread has no run.
    """
    first = [r.eps_max_delta for r in runs if r.spread == spreads[0]]
    if not first:
        return None
    bound = max(first) * (1.0 + EPS_TOLERANCE)
    largest = spreads[0]
    for spread in spreads[1:]:
        these = [r.eps_max_delta for r in runs if r.spread == spread]
        if not these or max(these) > bound:
            break
        largest = spread
    return largest


def caption(results: Sequence[SweepRun]) -> str:
    """Return what the tables' cells are and what runs they rest on."""
    seeds = sorted({r.seed for r in results if r.spread > 0})
    durations = ', '.join(f'{scenario} {duration:g} s' for scenario, duration in
                          dict.fromkeys((r.scenario, r.duration_s) for r in results))
    seed_text = (f'model_error_seed {seeds[0]}-{seeds[-1]} ({len(seeds)} seeds)'
                 if len(seeds) > 1 else f'model_error_seed {seeds[0]} (one seed)'
                 if seeds else 'no seed')
    return ('Each cell: the worst eps max in delta; the worst leader torque / limit, max; '
            'the runs within bounds (the verdict of dualarm_control/verdict.py, as the '
            f'comparison judges it) of the runs. {seed_text} per spread > 0; spread 0 is the '
            "URDF's plant, one run. Lockstep twin, each scenario's own duration "
            f'({durations}); {len(results)} runs. "eps unmoved up to": the largest spread '
            f"whose worst eps is within {EPS_TOLERANCE * 100:.0f} % of spread 0's.\n")


def table(results: Sequence[SweepRun], spreads: Sequence[float] = SPREADS) -> str:
    """Return the caption and the markdown tables: per scenario and strategy, per strategy.

    Per strategy: the worst over the scenarios; within bounds up to the largest spread
    that keeps every scenario within bounds that was at spread 0 (those named), eps
    unmoved up to the smallest spread of the scenarios'.
    """
    spreads = [s for s in spreads if any(r.spread == s for r in results)]
    header = ' | '.join(f'spread {s:g}' for s in spreads)
    lines = [caption(results),
             f'| scenario | strategy | {header} | within bounds up to | eps unmoved up to |',
             '|---' * (len(spreads) + 4) + '|']
    for (scenario, strategy), runs in _grouped(results, lambda r: (r.scenario,
                                                                   r.strategy)).items():
        lines.append(f'| {scenario} | {strategy} | {_cells(runs, spreads)} | '
                     f'{_spread_text(largest_within(runs, spreads), "not at 0")} | '
                     f'{_spread_text(largest_unmoved(runs, spreads), "-")} |')
    lines += ['', f'| strategy | {header} | within bounds up to | eps unmoved up to |',
              '|---' * (len(spreads) + 3) + '|']
    for strategy, runs in _grouped(results, lambda r: r.strategy).items():
        scenarios = _grouped(runs, lambda r: r.scenario)
        within = {scenario: largest_within(of, spreads) for scenario, of in scenarios.items()}
        held = [scenario for scenario, spread in within.items() if spread is not None]
        within_text = ('not at 0 in any scenario' if not held else
                       f'{min(within[s] for s in held):g} ({", ".join(held)})')
        unmoved = [largest_unmoved(of, spreads) for of in scenarios.values()]
        unmoved_text = _spread_text(None if None in unmoved else min(unmoved), '-')
        lines.append(f'| {strategy} | {_cells(runs, spreads)} | {within_text} | '
                     f'{unmoved_text} |')
    return '\n'.join(lines) + '\n'


def _cells(runs: Sequence[SweepRun], spreads: Sequence[float]) -> str:
    return ' | '.join(_cell([r for r in runs if r.spread == s]) for s in spreads)


def _grouped(runs: Sequence[SweepRun], key: Callable[[SweepRun], Any]
             ) -> dict[Any, list[SweepRun]]:
    grouped: dict[Any, list[SweepRun]] = {}
    for run in runs:
        grouped.setdefault(key(run), []).append(run)
    return grouped


def _spread_text(spread: float | None, none: str) -> str:
    return none if spread is None else f'{spread:g}'


__all__ = ['EPS_TOLERANCE', 'SCENARIOS', 'SEEDS', 'SPREADS', 'SweepRun', 'caption', 'jobs',
           'largest_unmoved', 'largest_within', 'run_one', 'sweep', 'table']
