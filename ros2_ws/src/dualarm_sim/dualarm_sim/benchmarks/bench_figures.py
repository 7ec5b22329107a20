"""The bench's figures as numbers and as a table: medians, speed-ups, printing."""

import statistics


def median_or_none(values: list) -> float | None:
    """Return the median of the values that are not None (None if none is)."""
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def _format(value) -> str:
    if value is None:
        return f'{"-":>14}'
    if isinstance(value, str):
        return f'{value:>14}'
    if isinstance(value, dict):
        return '  ' + ', '.join(f'{k} {_format(v).strip()}' for k, v in value.items())
    return f'{value:>14,.{3 if abs(value) < 10 else 1}f}'


HIGHER_IS_FASTER = ('_rtf', '_steps_per_s', '_rate_hz', '_msgs_per_s')
LOWER_IS_FASTER = ('_us', '_cpu_per_step_ms', 'estimator_batch_1e6_s',
                   'estimator_batch_1e6_one_blas_thread_s')


def speedups(current: dict, baseline: dict) -> dict:
    """Return current over baseline for the rates, baseline over current for the times."""
    result = {}
    for key, value in current.items():
        old = baseline.get(key)
        if isinstance(value, dict) and isinstance(old, dict) and key.endswith(LOWER_IS_FASTER):
            both = [k for k in value if isinstance(old.get(k), (int, float)) and value[k]]
            if both:                  # by scenario: each one's, e.g. twin_cpu_per_step_ms
                result[key] = {k: old[k] / value[k] for k in both}
            continue
        if not isinstance(value, (int, float)) or not isinstance(old, (int, float)):
            continue
        if key.endswith(HIGHER_IS_FASTER) and old > 0:
            result[key] = value / old
        elif key.endswith(LOWER_IS_FASTER) and value > 0:
            result[key] = old / value
    return result


def print_figures(figures: dict, old: dict, speedup: dict) -> None:
    """Print the figures' table; with a baseline's figures ``old``, theirs and the speed-ups."""
    header = f'{"figure":<34}{"value":>14}'
    if old:
        header += f'{"baseline":>14}{"speed-up":>10}'
    print(header)
    for name, value in figures.items():
        if name in ('baseline', 'speedup'):
            continue
        line = f'{name:<34}{_format(value)}'
        if old and not isinstance(value, dict):
            line += _format(old.get(name))
            line += f'{speedup[name]:>9.2f}x' if name in speedup else ''
        print(line)
        if old and isinstance(value, dict) and isinstance(old.get(name), dict):
            print(f'{"  baseline":<34}{_format(old[name])}')
            if isinstance(speedup.get(name), dict):
                print(f'{"  speed-up":<34}  ' + ', '.join(
                    f'{k} {v:.2f}x' for k, v in speedup[name].items()))
    if old:
        print(f'baseline: {figures["baseline"]["ref"]}')
