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
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from .. import arguments
from ..trajectory import Trajectory
from . import safety
from .errors import CollisionError, MoveRefused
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


def _rate(rate_hz, name: str = "rate_hz") -> float:
    return arguments.real_scalar(rate_hz, name, lo=1.0, hi=MAX_RATE_HZ, unit="Hz",
                               hint="samples per second, e.g. 100")


def _duration(duration) -> float:
    d = arguments.real_scalar(duration, "duration", lo=0.0, hi=MAX_DURATION_S, unit="s")
    if d <= 0:
        raise ValueError(f"duration is {d:g}; give a positive number of seconds")
    return d


class Teaching:
    """record, replay and follow (part of Arm)."""

    # -- reading positions with the servo time ---------------------------------------------------

    def _read_timed(self, timer: TickTimer) -> tuple[float, np.ndarray]:
        """(servo time since the timer started, joint positions), in one Sync Read; the gripper
        too while its effort is on (its finger limits are watched)."""
        guard = self.gripper.guarding
        ids = self.all_ids if guard else self.joint_ids
        regs = self.bus.sync_read_registers(ids, ["realtime_tick", "present_position"], si=True)
        if guard:
            self.gripper._guard(float(regs["present_position"][-1]))
        return timer.feed(regs["realtime_tick"][0]), regs["present_position"][:len(self.joint_ids)]

    def record(self, duration: float, rate_hz: float = 100.0) -> Trajectory:
        """Joint positions every 1/rate_hz s of servo time for ``duration`` s: a ``Trajectory``
        (t from 0, in servo time; velocities by finite differences). For teach mode, turn
        torque off first and move the arm by hand."""
        duration, rate = _duration(duration), _rate(rate_hz)
        with self._faults():
            timer, ts, qs, k = TickTimer(), [], [], 0
            while True:
                now, q = self._read_timed(timer)
                if not ts or now > ts[-1]:
                    ts.append(now)
                    qs.append(q)
                if now >= duration:
                    break
                k = max(k + 1, math.floor(now * rate) + 1)
                self._pause(max(0.001, min(k / rate, duration) - now))   # at least a tick
        return Trajectory.from_samples(ts, np.array(qs), joint_names=self.model.joint_names)

    # -- streaming --------------------------------------------------------------------------------

    def _check_stream(self, traj: Trajectory) -> None:
        """Limits and speeds of a trajectory, and the table and base along all of it (sampled
        so that no joint turns more than ``safety.PATH_STEP_RAD`` between checks)."""
        safety.check_trajectory(traj, self.limits)
        step = np.abs(np.diff(traj.q, axis=0)).max(initial=0.0)
        k = max(1, int(np.ceil(step / safety.PATH_STEP_RAD)))
        t = np.linspace(traj.t[0], traj.t[-1], (len(traj.t) - 1) * k + 1) if len(traj.t) > 1 \
            else traj.t
        chunk = safety.MAX_PATH_SAMPLES
        for i in range(0, len(t), chunk):
            ti = t[i:i + chunk]
            safety.check_clearance(ti - traj.t[0], traj.at(ti), self.base_pose,
                                   q_start=traj.q[0])

    def _stream(self, times: np.ndarray, Q: np.ndarray, wp_mt: float, wp_at: float,
                measure: bool = False) -> bool | Trajectory:
        """Send goal ``Q[k]`` at servo time ``times[k]`` (from now) with the profile (wp_mt,
        wp_at), then wait for the arm to stop; the trajectory time is restored afterwards.
        Returns True (or, with ``measure``, the positions read along the way)."""
        goals = [safety.joint_goal(q, self.limits) for q in Q]
        timer, ts, qs = TickTimer(), [], []
        try:
            self._write_profile(wp_mt, wp_at)
            for t_k, goal in zip(times.tolist(), goals):
                now, q = self._read_timed(timer)
                if measure and (not ts or now > ts[-1]):
                    ts.append(now)
                    qs.append(q)
                if t_k > now:
                    self._pause(t_k - now)
                self.bus.write_positions(self.joint_ids, goal)
                self._commands = goal
            if measure:
                ok = self._settle(timer, ts, qs, wp_mt)
            else:
                ok = self._wait_motion(wp_mt)
        except BaseException:
            self._halt()
            raise
        finally:
            self._write_profile(*self._timing(None, None))
        if not measure or not ok:
            return ok
        return Trajectory.from_samples(ts, np.array(qs), joint_names=self.model.joint_names)

    def _settle(self, timer: TickTimer, ts: list, qs: list, wp_mt: float) -> bool:
        """Keep recording until the arm has stopped (at most wp_mt plus a margin)."""
        end = timer.elapsed + wp_mt + 1.0
        while True:
            regs = self.bus.sync_read_registers(
                self.joint_ids, ["realtime_tick", "moving", "moving_status", "present_position"],
                si=True)
            now = timer.feed(regs["realtime_tick"][0])
            if now > ts[-1]:
                ts.append(now)
                qs.append(regs["present_position"])
            busy = (regs["moving"] != 0) | (regs["moving_status"].astype(int) & 2 != 0)
            if not busy.any() or now > end:
                return True
            self._pause(0.01)

    def replay(self, trajectory: Trajectory, rate_hz: float = 50.0,
               wp_moving_time: float | None = None, wp_accel_time: float | None = None,
               moving_time: float | None = None) -> Trajectory | bool:
        """Run a joint ``Trajectory`` (recorded, or planned in ``rx150lab.trajectory``) on the
        arm: first a checked move to its start (``moving_time``: the trajectory time), then one
        goal every 1/rate_hz s of servo time (profile ``wp_moving_time``, default 2/rate_hz,
        ramp ``wp_accel_time``, default 0: each goal is approached at a constant speed, so the
        servos follow the stream without overshooting it). Returns the measured positions as a
        ``Trajectory`` (t from the start of the run), or False if refused (the reason is
        printed)."""
        if not isinstance(trajectory, Trajectory):
            raise TypeError(f"trajectory must be a rx150lab.trajectory.Trajectory (from record, "
                            f"joint_trajectory, polynomial_trajectory ...), not "
                            f"{arguments.show(trajectory)}")
        n = self.model.n_joints
        if trajectory.n_joints != n:
            raise ValueError(f"trajectory has {trajectory.n_joints} joints; the arm has {n} "
                             f"({', '.join(self.model.joint_names)})")
        rate = _rate(rate_hz)
        if trajectory.duration > MAX_DURATION_S:
            raise ValueError(f"trajectory lasts {trajectory.duration:g} s; at most "
                             f"{MAX_DURATION_S:g} s can be replayed at once")
        wp_mt, wp_at = self._timing(2.0 / rate if wp_moving_time is None else wp_moving_time,
                                    0.0 if wp_accel_time is None else wp_accel_time)
        times = np.arange(0.0, trajectory.duration + 0.5 / rate, 1.0 / rate)
        times[-1] = min(times[-1], trajectory.duration)
        Q = trajectory.at(trajectory.t[0] + times)
        with self._faults():
            try:
                self._require_torque("replay a trajectory")
                self._check_stream(trajectory)
            except MoveRefused as exc:
                return self._refuse(exc)
            if not self.set_joint_positions(Q[0], moving_time=moving_time):
                return False
            return self._stream(times, Q, wp_mt, wp_at, measure=True)

    def follow(self, leader, duration: float = 10.0, rate_hz: float = 100.0, *,
               teach: bool = True, record: bool = False) -> FollowStats:
        """Copy ``leader``'s joint positions onto this arm every 1/rate_hz s of servo time, for
        ``duration`` s. With ``teach`` the leader's torque goes off first (move it by hand). Each
        goal is clamped to the limits, slowed to the velocity limits, and held back where it
        would put this arm into the table or its base. ``record`` keeps both arms' positions
        (one more read per cycle)."""
        from .core import Arm

        if not isinstance(leader, Arm):
            raise TypeError(f"leader must be an Arm, not {arguments.show(leader)}")
        if leader is self:
            raise ValueError("an arm cannot follow itself: give the other arm as leader")
        duration, rate = _duration(duration), _rate(rate_hz)
        if not isinstance(teach, bool) or not isinstance(record, bool):
            raise TypeError("teach and record must be True or False")
        with self._faults(), leader._faults():
            try:
                self._require_torque("follow")
            except MoveRefused as exc:
                self._refuse(exc)
                return FollowStats(0, 0.0, 0.0, math.nan, math.nan, math.nan, 0, 0)
            if teach and leader._torque:
                leader.torque_off()
            return self._follow_loop(leader, duration, rate, record)

    def _follow_loop(self, leader, duration: float, rate: float, record: bool) -> FollowStats:
        period = 1.0 / rate
        lim = self.limits
        lo = np.maximum(lim.lower, lim.servo_lower)
        hi = np.minimum(lim.upper, lim.servo_upper)
        goal = self._commands.copy()
        timer, k, last = TickTimer(), 0, 0.0
        latencies, limited, held = [], 0, 0
        lead_rec, follow_rec = ([], []), ([], [])
        try:
            self._write_profile(*self._timing(2 * period, 0.0))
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
                    safety.check_clearance([0.0], cand[None], self.base_pose, q_start=goal,
                                           margin=FOLLOW_CLEARANCE)
                except CollisionError:
                    held += 1
                else:
                    goal = cand
                    self.bus.write_positions(self.joint_ids, goal)
                    self._commands = goal
                latencies.append(time.perf_counter() - w0)
                if record:
                    if not lead_rec[0] or now > lead_rec[0][-1]:
                        lead_rec[0].append(now)
                        lead_rec[1].append(regs["present_position"])
                        follow_rec[0].append(now)
                        follow_rec[1].append(self.bus.read_positions(self.joint_ids))
                last = now
                if now >= duration:
                    break
                k = max(k + 1, math.floor(now * rate) + 1)
                self._pause(max(0.001, min(k * period, duration) - now))   # at least a tick
        except BaseException:
            self._halt()
            raise
        finally:
            self._write_profile(*self._timing(None, None))
        names = self.model.joint_names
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
