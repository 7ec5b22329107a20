"""The compensation supervisor node's core object: its steps by stamp, resends and reports.

No ROS here: the node (nodes/compensation_supervisor.py) converts the messages, offers
each input to :class:`SupervisorExchange` and publishes what it returns; the laws are
:class:`dualarm_control.supervisor.Supervisor`'s.
"""

from __future__ import annotations

from collections import deque
from typing import Any

import numpy as np

from dualarm_control.arm_model import ArmModel
from dualarm_control.exchange import StampJoin
from dualarm_control.supervisor import (
    Supervisor,
    SupervisorInputs,
    SupervisorOutput,
    SupervisorSettings,
    TrackingInput,
)

# the inputs of one step, all stamped t_k: both arms' joints (q, qd), the leader's reference
# (q_d, qd_d), its TrackingInput and both wrist readings (6,)
STEP_INPUTS = ('leader_state', 'leader_reference', 'tracking', 'follower_state',
               'follower_wrench', 'leader_wrench')


class SupervisorExchange:
    """The supervisor in the cell's exchange: which inputs make a step, and what is resent.

    The inputs of a step (STEP_INPUTS) are gathered by stamp (exchange.StampJoin, its
    ``lead`` the leader's tracking): in ``clock_mode: realtime`` a step is computed only for
    the newest stamp it has heard of (a backlog is dropped, not answered late: the node's
    inputs keep the newest few messages), in lockstep for every stamp in order. Each stamp
    is stepped once. A state the plant sends again (lockstep: unanswered for its resend
    period) is not stepped again (the laws integrate: a second step of the same state
    changed what followed, and the run differed from its twin;
    tests/graph/test_lockstep_resend.py); its arrival sends again the messages of the step
    before, which the arms answer it with, and of its own step if computed: one of them
    lost (a reader that matched late at the start, say) is sent again within the plant's
    resend period. The messages are the caller's (:attr:`sent`), kept as they are.
    """

    def __init__(self, leader: ArmModel, follower: ArmModel, settings: SupervisorSettings,
                 realtime: bool) -> None:
        """Step a :class:`Supervisor` of both arms' models; ``realtime``: the newest only."""
        self.leader, self.follower, self.settings = leader, follower, settings
        self.supervisor = Supervisor(leader, follower, settings)
        self.join = StampJoin(STEP_INPUTS, newest_only=realtime, lead='tracking')
        self._state_stamp: int | None = None              # the newest state's stamp
        self.sent: deque[Any] = deque(maxlen=2)   # the messages of the last two steps

    def restart(self) -> None:
        """Start afresh (time started again): nothing integrated, no known load."""
        strategy = self.supervisor.strategy
        self.supervisor = Supervisor(self.leader, self.follower, self.settings)
        self.supervisor.set_strategy(strategy)
        self.join.reset()
        self._state_stamp = None
        self.sent.clear()

    def offer(self, stamp: int, name: str, value: Any) -> tuple[list, dict[str, Any] | None]:
        """Take one checked input of step ``stamp`` [ns].

        :return: what to send again, oldest first (the last two steps' messages when the
            newest state came again; no step newer than the newest state is ever
            computed), and the step's inputs by name once all of ``stamp`` are in.
        """
        resend = []
        if name == 'leader_state':
            if stamp == self._state_stamp:     # the plant sent state ``stamp`` again
                resend = list(self.sent)
            self._state_stamp = stamp
        return resend, self.join.offer(stamp, name, value)

    def step(self, stamp: int, inputs: dict[str, Any]) -> SupervisorOutput:
        """Return step ``stamp``'s wrenches from its inputs (those :meth:`offer` returned)."""
        return self.supervisor.step(SupervisorInputs.from_step(stamp, inputs))

    def status(self, output: SupervisorOutput, tracking: TrackingInput) -> dict[str, Any]:
        """Return what /compensation/status says of a step, but its header and wrenches.

        dualarm_msgs/CompensationStatus's fields by name: the strategy, whether Strategy 2
        acts, the leader's error and its bound [m], the joints at their limit, the known
        load, Strategy 2's torque correction [N m] and split, Strategy 1's handover.
        """
        supervisor, result = self.supervisor, output.compensation
        load = supervisor.load
        load_known = supervisor.strategy == 'load_estimation' and load is not None
        fields = {}
        if result is not None:
            fields.update(torque_correction_norm=result.torque_correction_norm,
                          torque_correction=result.torque_correction,
                          b1=result.split.b1, b2=result.split.b2)
        else:
            fields['torque_correction'] = [0.0] * self.leader.nv
        step = output.strategy1
        if step is not None and step.share is not None:
            fields.update(handover=step.handover,
                          distribution_min_margin=step.share.distribution.min_margin,
                          distribution_feasible=step.share.distribution.feasible)
        return dict(
            fields, strategy=supervisor.strategy,
            compensation_active=bool(result is not None and result.active),
            position_error=float(np.linalg.norm(output.error)),
            position_error_bound=supervisor.settings.position_error_bound,
            joint_names=self.leader.joint_names,
            joint_at_torque_limit=[bool(v) for v in tracking.at_limit],
            load_known=load_known, load_mass=float(load.mass) if load_known else 0.0)

    def diagnostics(self) -> dict[str, Any]:
        """Return the strategy, the known load and the steps skipped, for /diagnostics."""
        load = self.supervisor.load
        return {'strategy': self.supervisor.strategy, 'load_known': load is not None,
                'load_mass_kg': 0.0 if load is None else load.mass,
                'steps skipped (a newer one came)': self.join.skipped}

