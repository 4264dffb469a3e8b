"""Teach mode, trajectories streamed to the servos, and leader-follower.

- ``record(duration, rate_hz)``: joint positions sampled while the arm is moved by hand (torque
  off) or runs on its own, timestamped by the servos' Realtime Tick; a ``Trajectory``.
- ``replay(trajectory)``: the arm goes to the trajectory's start (a checked move), then follows
  it, one goal every 1/rate_hz s of servo time; returns what the arm really did (a measured
  ``Trajectory``, for tracking-error plots).
- ``follow(leader, duration, rate_hz)``: this arm (the follower) copies a torque-off leader
  moved by hand, as in the thesis's two-arm setup; returns the loop's measured rate and latency.

Streaming is how Interbotix's driver runs a JointTrajectory: each goal goes to the servos with a
short time-based profile (``wp_moving_time``/``wp_accel_time``) while the next one is already on
its way, so the servos blend them into one motion; a servo then lags its goal by about
wp_moving_time − wp_accel_time (replay and follow use no ramp: a servo that gets a new goal
while moving keeps the ramp's acceleration, and a short ramp's is small, so it would overshoot).
Everything streamed is checked first as a whole (limits, speeds, table and base along the whole
path), and every goal again as it is sent.

``Teaching`` is built on the arm's ``Drive`` (``arm.teaching``), beside the gripper; the Arm's
``record``, ``replay`` and ``follow`` are its methods, with the Arm's way of refusing (print and
return False, or raise with ``strict``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .. import arguments
from ..trajectory import Trajectory
from . import safety
from .drive import Drive, timeout_for
from .errors import CollisionError
from .timing import TickTimer

__all__ = ["Teaching", "FollowStats", "follow", "MAX_RATE_HZ"]

#: the fastest sampling or streaming rate (Hz) the Arm accepts (the Realtime Tick counts ms)
MAX_RATE_HZ = 500.0
#: the longest recording or replay (s)
MAX_DURATION_S = 3600.0
#: how far (m) a follower keeps above the table: the leader is moved freely by hand, and the
#: follower's servos should not brush the table while they catch up with it
FOLLOW_CLEARANCE = 0.005


@dataclass(frozen=True)
class FollowStats:
    """What a leader-follower run measured.

    ``rate_hz``: loop iterations per second of servo time; ``latency_s`` (median),
    ``latency_p95_s`` and ``latency_max_s``: wall time from asking for the leader's positions to
    the follower's goal being sent (on the simulator the host's cost; on real arms it includes
    the bus);
    ``limited``: cycles where a joint was slowed to its velocity limit; ``held``: cycles where
    the leader's pose would have put the follower into the table or its base, so it held still.
    ``leader`` and ``follower`` are the recorded positions (with ``record=True``).
    """

    samples: int
    duration_s: float
    rate_hz: float
    latency_s: float
    latency_max_s: float
    latency_p95_s: float
    limited: int
    held: int
    leader: Trajectory | None = None
    follower: Trajectory | None = None

    @classmethod
    def refused(cls) -> FollowStats:
        """What a run that was refused before it started measured: nothing."""
        return cls(0, 0.0, 0.0, math.nan, math.nan, math.nan, 0, 0)


def _rate(rate_hz, name: str = "rate_hz") -> float:
    return arguments.real_scalar(rate_hz, name, lo=1.0, hi=MAX_RATE_HZ, unit="Hz",
                               hint="samples per second, e.g. 100")


def _duration(duration) -> float:
    d = arguments.real_scalar(duration, "duration", lo=0.0, hi=MAX_DURATION_S, unit="s")
    if d <= 0:
        raise ValueError(f"duration is {d:g}; give a positive number of seconds")
    return d


class Teaching:
    """record, streaming, replay and follow, on one arm's ``Drive``."""

    def __init__(self, drive: Drive):
        if not isinstance(drive, Drive):
            raise TypeError(f"drive must be the arm's Drive (arm.drive), not "
                            f"{arguments.show(drive)}")
        self.drive = drive

    def record(self, duration: float, rate_hz: float = 100.0) -> Trajectory:
        """Joint positions every 1/rate_hz s of servo time for ``duration`` s: a ``Trajectory``
        (t from 0, in servo time; velocities by finite differences). For teach mode, turn
        torque off first and move the arm by hand."""
        duration, rate = _duration(duration), _rate(rate_hz)
        drive = self.drive
        with drive.faults():
            timer, ts, qs, k = TickTimer(), [], [], 0
            while True:
                now, q = drive.read_timed(timer)
                if not ts or now > ts[-1]:
                    ts.append(now)
                    qs.append(q)
                if now >= duration:
                    break
                k = max(k + 1, math.floor(now * rate) + 1)
                drive.idle(max(0.001, min(k / rate, duration) - now))   # at least a tick
        return Trajectory.from_samples(ts, np.array(qs), joint_names=drive.model.joint_names)

    # -- streaming --------------------------------------------------------------------------------

    def check_stream(self, traj: Trajectory) -> None:
        """Limits and speeds of a trajectory, and the table and base along all of it (sampled
        so that no joint turns more than ``safety.PATH_STEP_RAD`` between checks); MoveRefused
        says why not."""
        drive = self.drive
        safety.check_trajectory(traj, drive.limits)
        step = np.abs(np.diff(traj.q, axis=0)).max(initial=0.0)
        k = max(1, int(np.ceil(step / safety.PATH_STEP_RAD)))
        t = np.linspace(traj.t[0], traj.t[-1], (len(traj.t) - 1) * k + 1) if len(traj.t) > 1 \
            else traj.t
        chunk = safety.MAX_PATH_SAMPLES
        for i in range(0, len(t), chunk):
            ti = t[i:i + chunk]
            safety.check_clearance(ti - traj.t[0], traj.at(ti), drive.base_pose,
                                   q_start=traj.q[0], model=drive.model)

    def stream(self, times: np.ndarray, Q: np.ndarray, wp_mt: float, wp_at: float,
               measure: bool = False) -> bool | Trajectory:
        """Send goal ``Q[k]`` at servo time ``times[k]`` (from now) with the profile (wp_mt,
        wp_at), then wait for the arm to stop; the trajectory time is restored afterwards.
        Returns True (or, with ``measure``, the positions read along the way); MoveTimeout if
        the arm does not stop in time. Check the stream first (``check_stream``)."""
        drive = self.drive
        goals = [drive.checked_goal(q) for q in Q]
        timer, ts, qs = TickTimer(), [], []
        try:
            try:
                drive.write_profile(wp_mt, wp_at)
                for t_k, goal in zip(times.tolist(), goals):
                    now, q = drive.read_timed(timer)
                    if measure and (not ts or now > ts[-1]):
                        ts.append(now)
                        qs.append(q)
                    if t_k > now:
                        drive.idle(t_k - now)
                    drive.send_goal(goal)
                if measure:
                    self._settle(timer, ts, qs, wp_mt)
            except BaseException:
                drive.halt()
                raise
            if not measure:   # its own halt on a fault; a timeout leaves the arm where it is
                drive.wait_until_stopped(timeout_for(wp_mt), expected_s=wp_mt)
        finally:
            drive.restore_profile()
        if not measure:
            return True
        return Trajectory.from_samples(ts, np.array(qs), joint_names=drive.model.joint_names)

    def _settle(self, timer: TickTimer, ts: list, qs: list, wp_mt: float) -> None:
        """Keep recording until the arm has stopped (at most wp_mt plus a margin)."""
        drive = self.drive
        end = timer.elapsed + wp_mt + 1.0
        while True:
            regs = drive.bus.sync_read_registers(
                drive.joint_ids, ["realtime_tick", "moving", "moving_status", "present_position"],
                si=True)
            now = timer.feed(regs["realtime_tick"][0])
            if now > ts[-1]:
                ts.append(now)
                qs.append(regs["present_position"])
            busy = (regs["moving"] != 0) | (regs["moving_status"].astype(int) & 2 != 0)
            if not busy.any() or now > end:
                return
            drive.idle(0.01)

    def replay(self, trajectory: Trajectory, rate_hz: float,
               wp_moving_time: float | None, wp_accel_time: float | None,
               move_to_start: Callable[[np.ndarray], bool]) -> Trajectory | bool:
        """Run a joint ``Trajectory`` (see ``Arm.replay``): checked as a whole (MoveRefused),
        ``move_to_start(q)`` (the Arm's checked move; False stops here), then streamed."""
        if not isinstance(trajectory, Trajectory):
            raise TypeError(f"trajectory must be a rx150lab.trajectory.Trajectory (from record, "
                            f"joint_trajectory, polynomial_trajectory ...), not "
                            f"{arguments.show(trajectory)}")
        drive = self.drive
        n = drive.model.n_joints
        if trajectory.n_joints != n:
            raise ValueError(f"trajectory has {trajectory.n_joints} joints; the arm has {n} "
                             f"({', '.join(drive.model.joint_names)})")
        rate = _rate(rate_hz)
        if trajectory.duration > MAX_DURATION_S:
            raise ValueError(f"trajectory lasts {trajectory.duration:g} s; at most "
                             f"{MAX_DURATION_S:g} s can be replayed at once")
        wp_mt, wp_at = drive.timing(2.0 / rate if wp_moving_time is None else wp_moving_time,
                                    0.0 if wp_accel_time is None else wp_accel_time)
        times = np.arange(0.0, trajectory.duration + 0.5 / rate, 1.0 / rate)
        times[-1] = min(times[-1], trajectory.duration)
        Q = trajectory.at(trajectory.t[0] + times)
        with drive.faults():
            drive.require_torque("replay a trajectory")
            self.check_stream(trajectory)
            if not move_to_start(Q[0]):
                return False
            return self.stream(times, Q, wp_mt, wp_at, measure=True)

    def follow(self, leader: Drive, duration: float = 10.0, rate_hz: float = 100.0, *,
               teach: bool = True, record: bool = False) -> FollowStats:
        """Copy ``leader``'s joint positions onto this arm (see ``Arm.follow``); MoveRefused
        with this arm's torque off."""
        if not isinstance(leader, Drive):
            raise TypeError(f"leader must be an Arm's Drive, not {arguments.show(leader)}")
        if leader is self.drive:
            raise ValueError("an arm cannot follow itself: give the other arm as leader")
        duration, rate = _duration(duration), _rate(rate_hz)
        if not isinstance(teach, bool) or not isinstance(record, bool):
            raise TypeError("teach and record must be True or False")
        with self.drive.faults(), leader.faults():
            self.drive.require_torque("follow")
            if teach and leader.torque_enabled:
                leader.torque_off()
            return self._follow_loop(leader, duration, rate, record)

    def _follow_loop(self, leader: Drive, duration: float, rate: float,
                     record: bool) -> FollowStats:
        drive = self.drive
        period = 1.0 / rate
        lim = drive.limits
        lo = np.maximum(lim.lower, lim.servo_lower)
        hi = np.minimum(lim.upper, lim.servo_upper)
        goal = drive.commands
        timer, k, last = TickTimer(), 0, 0.0
        latencies, limited, held = [], 0, 0
        lead_rec, follow_rec = ([], []), ([], [])
        try:
            drive.write_profile(*drive.timing(2 * period, 0.0))
            while True:
                w0 = time.perf_counter()
                regs = leader.bus.sync_read_registers(
                    leader.joint_ids, ["realtime_tick", "present_position"], si=True)
                now = timer.feed(regs["realtime_tick"][0])
                target = np.clip(regs["present_position"], lo, hi)
                reach = lim.velocity * max(now - last, period)
                step = np.clip(target - goal, -reach, reach)
                limited += bool(np.any(np.abs(target - goal) > reach))
                cand = goal + step
                try:
                    safety.check_clearance([0.0], cand[None], drive.base_pose, q_start=goal,
                                           margin=FOLLOW_CLEARANCE, model=drive.model)
                except CollisionError:
                    held += 1
                else:
                    goal = drive.send_goal(cand)
                latencies.append(time.perf_counter() - w0)
                if record:
                    if not lead_rec[0] or now > lead_rec[0][-1]:
                        lead_rec[0].append(now)
                        lead_rec[1].append(regs["present_position"])
                        follow_rec[0].append(now)
                        follow_rec[1].append(drive.bus.read_positions(drive.joint_ids))
                last = now
                if now >= duration:
                    break
                k = max(k + 1, math.floor(now * rate) + 1)
                drive.idle(max(0.001, min(k * period, duration) - now))   # at least a tick
        except BaseException:
            drive.halt()
            raise
        finally:
            drive.restore_profile()
        names = drive.model.joint_names
        trajs = [Trajectory.from_samples(t, np.array(q), joint_names=names)
                 if record and len(t) else None for t, q in (lead_rec, follow_rec)]
        n = len(latencies)
        return FollowStats(n, last, (n - 1) / last if last > 0 else math.nan,
                           float(np.median(latencies)), float(np.max(latencies)),
                           float(np.percentile(latencies, 95)), limited, held, *trajs)


def follow(leader, follower, duration: float = 10.0, rate_hz: float = 100.0, *,
           teach: bool = True, record: bool = False) -> FollowStats:
    """``follower.follow(leader, ...)``: the follower copies the (torque-off) leader."""
    return follower.follow(leader, duration, rate_hz, teach=teach, record=record)
