"""ros2 bag info: an MCAP bag's summary, as rosbag2 prints it."""

import sys


def bag_info(args) -> int:
    """ros2 bag info BAG: duration, messages, each topic with its type and count."""
    from mcap.reader import make_reader

    from dualarm_sim.bringup.bag import bag_file, read_run

    path = bag_file(args.bag)
    with open(path, 'rb') as stream:
        summary = make_reader(stream).get_summary()
    if summary is None or summary.statistics is None:
        print(f'cell.py: {path} has no summary (a recorder killed mid-run): read it with '
              'dualarm_sim.bringup.bag.read_messages', file=sys.stderr)
        return 1
    stats = summary.statistics
    start, end = stats.message_start_time, stats.message_end_time
    print(f'Files:             {path.name}')
    print(f'Bag size:          {path.stat().st_size / 2 ** 20:.1f} MiB')
    print('Storage id:        mcap')
    print(f'Duration:          {(end - start) * 1e-9:.3f}s')
    print(f'Start:             {start * 1e-9:.9f}')
    print(f'End:               {end * 1e-9:.9f}')
    print(f'Messages:          {stats.message_count}')
    schemas = summary.schemas
    lines = []
    for channel_id, channel in sorted(summary.channels.items(), key=lambda c: c[1].topic):
        type_name = schemas[channel.schema_id].name if channel.schema_id in schemas else ''
        lines.append(f'Topic: {channel.topic} | Type: {type_name} | '
                     f'Count: {stats.channel_message_counts.get(channel_id, 0)} | '
                     f'Serialization Format: {channel.message_encoding}')
    for index, line in enumerate(lines):
        print(('Topic information: ' if index == 0 else ' ' * 19) + line)
    run = read_run(path)
    if run is not None:
        print(f"Run:               {run.get('scenario')}, strategy {run.get('strategy')}, "
              f"{run.get('clock_mode')} (every node's parameters recorded)")
    return 0
