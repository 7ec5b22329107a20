"""A lockstep run is the same when a node stalls: resent states are not stepped twice.

The paper's 8 kg scenario under Strategy 2 (plant, leader, follower, supervisor as
processes, both arms waiting for the supervisor's wrenches as the starter runs them),
3.9 s; compensation is active from 2.89 s. Once the tracking reaches 3.1 s the follower's
process is stopped for 0.7 s (SIGSTOP, a machine stalling it): the plant resends the
unanswered state every 0.25 s, and every node hears it again. The supervisor's laws
integrate; stepping a resent state again changed its output and what followed. The run
must equal the same run without the stall, message for message.
"""

import pytest
from ros_graph import (
    graph_environment,
    lockstep_cell,
    private_domain,
    run_lockstep_graph,
    share,
)

from dualarm_msgs.msg import CompensationStatus, LeaderTracking

SCENARIO = share('dualarm_control', 'scenarios', 'paper_section4.yaml')
STEPS = 3900
TOPICS = {'/leader/tracking': LeaderTracking, '/compensation/status': CompensationStatus}


@pytest.fixture(scope='module')
def runs():
    cell = lockstep_cell(SCENARIO, f'duration:={STEPS * 1e-3}')
    cell['compensation_supervisor'][2].append('strategy:=force_compensation')
    nodes = [(package, name, files, overrides)
             for name, (package, files, overrides) in cell.items() if name != 'load_estimator']
    results = {}
    with private_domain() as domain_id:
        env = graph_environment(domain_id)
        for stall in (None, ('follower_force_controller', 3_100_000_000, 0.7)):
            heard = {}
            messages = run_lockstep_graph(env, nodes, TOPICS, STEPS, stall=stall, raw=heard)
            results['stalled' if stall else 'plain'] = (messages, heard)
    return results


def test_a_stalled_node_leaves_the_lockstep_run_as_it_was(runs):
    plain, _ = runs['plain']
    stalled, heard = runs['stalled']
    # the stall made the plant resend: some states were answered more than once
    tracking_stamps = [m.header.stamp.sec * 10 ** 9 + m.header.stamp.nanosec
                       for m in heard['/leader/tracking']]
    assert len(tracking_stamps) > len(set(tracking_stamps))
    # ... while compensation was active, and the run is the same, message for message
    assert sum(m.compensation_active for m in plain['/compensation/status']) > 500
    for topic in TOPICS:
        assert len(stalled[topic]) == len(plain[topic]) == STEPS
        for a, b in zip(plain[topic], stalled[topic], strict=True):
            assert a == b, (topic, a.header.stamp)
