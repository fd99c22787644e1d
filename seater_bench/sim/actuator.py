"""The robot's actuator (plant.actuator, docs/actuator.md): between the zero-order hold and the
plant, each axis (v, omega) turns the command it receives into the velocity the plant drives.

A Hammerstein chain per axis, as Nav2's latency benchmark's plant: the command u (as it
reaches the robot, after the `loop:` delays) -> deadband (|u| < b gives 0) -> gain g ->
transport delay d (the value commanded d seconds ago; 0 before the first) -> first-order lag
tau -> the acceleration limits (|velocity| grows by at most a h, shrinks by at most a' h in a
step of h, through zero within the step as Nav2's `reachable`) -> plus N(0, sigma^2) noise while
the robot moves (the lag's state stays noise-free).

The plant's step: each piece of the hold (dt without loop delays) is one step h, split where a
delayed command arrives, so the lag's input is constant over every step. Over such a step the
lag is discretised exactly, y+ = r + (y - r) e^{-h/tau}, and the plant drives the exact mean of
the response, r + (y - r) (tau / h) (1 - e^{-h/tau}); where a rate limit binds, the clamped
endpoint and the trapezoid mean (y + y+) / 2 (exact for the ramp a limit drives).

All of it in plain floats (math, not numpy) to keep a step within microseconds of the bare plant.
"""

from __future__ import annotations

import copy
import math
from collections import deque

import numpy as np

from ..scenario.actuator_schema import Actuator, AxisParams
from ..scenario.spec import RunSpec
from .plant import KinematicPlant, PlantModel, PlantSample

_EPS = 1e-9  # seconds: two instants closer than this are the same instant
_MOVING = 1e-3  # noise acts while |v| or |omega| exceeds this (Nav2's rule)
_DRAW_BLOCK = 256  # noise draws taken from the generator at once (an even number: 2 per step)


def reachable(y: float, accel: float, decel: float, h: float) -> tuple[float, float]:
    """The velocities reachable in h from y: away from zero by at most accel h, towards it by at
    most decel h, through zero within the step (then accelerating for the rest of it)."""
    a, d = accel * h, decel * h
    if y >= 0.0:
        low = y - d if y >= d else -accel * (h - y / decel)
        return low, y + a
    high = y + d if -y >= d else accel * (h + y / decel)
    return y - a, high


class _Axis:
    """One axis's state: the lag's output y and the commands still inside the transport delay.
    Its parameters are unpacked into plain floats once (the step reads them every plant step),
    and the lag's factors for the last step length are kept (most steps have the same h)."""

    __slots__ = (
        "params", "y", "commands", "reference", "deadband", "gain", "delay_s", "tau_s",
        "accel", "decel", "_h", "_decay", "_tau_over_h", "_one_minus_decay",
    )  # fmt: skip

    def __init__(self, params: AxisParams):
        self.params = params
        self.y = 0.0
        # (time the command was given, its value after deadband and gain), oldest first
        self.commands: deque[tuple[float, float]] = deque()
        self.reference = 0.0  # the delayed value acting now
        self.deadband, self.gain = params.deadband, params.gain
        self.delay_s, self.tau_s = params.delay_s, params.tau_s
        self.accel = params.accel_max_per_s2
        self.decel = params.decel_max_per_s2 if params.decel_max_per_s2 is not None else self.accel
        self._h = math.nan  # the step length the factors below are for
        self._decay = self._tau_over_h = self._one_minus_decay = 0.0

    def command(self, t: float, u: float) -> None:
        shaped = 0.0 if abs(u) < self.deadband else self.gain * u
        if self.delay_s == 0.0:
            self.reference = shaped
        else:
            self.commands.append((t + self.delay_s, shaped))

    def next_arrival(self, t: float) -> float:
        """Take every command due at t; when the next one arrives (inf: none pending)."""
        commands = self.commands
        while commands and commands[0][0] <= t + _EPS:
            self.reference = commands.popleft()[1]
        return commands[0][0] if commands else math.inf

    def advance(self, h: float) -> float:
        """Move y over a step of h with the reference constant; the mean velocity over it."""
        y, r, tau = self.y, self.reference, self.tau_s
        if h <= 0.0:
            return y
        if tau > 0.0:
            if h != self._h:
                self._h, self._decay = h, math.exp(-h / tau)
                self._tau_over_h, self._one_minus_decay = tau / h, 1.0 - self._decay
            new = r + (y - r) * self._decay
            mean = r + (y - r) * self._tau_over_h * self._one_minus_decay
        else:
            new = mean = r
        if self.accel is not None:
            low, high = reachable(y, self.accel, self.decel, h)  # type: ignore[arg-type]
            if not low <= new <= high:
                new = min(max(new, low), high)
                mean = 0.5 * (y + new)
        self.y = new
        return mean


def _wrapped(angle: float) -> float:
    """control.model.wrap_angle on a float in plain arithmetic: the same bits (np.mod is
    Python's float %), without numpy's per-call cost."""
    wrapped = (angle + math.pi) % (2.0 * math.pi) - math.pi
    return wrapped + 2.0 * math.pi if wrapped <= -math.pi else wrapped


class ActuatedPlant:
    """A plant behind the actuator: step(command, duration) drives the actuator's velocity.

    In front of the Euler kinematic plant (the actuator's usual plant) the pieces of a step are
    integrated here in floats, in the order of operations of control.model.euler_step, and the
    plant's state is set once at the end: bit-identical, without a numpy step per piece."""

    def __init__(self, plant: PlantModel, actuator: Actuator, rng: np.random.Generator | None):
        v, omega = actuator.axes()
        self.plant = plant
        self.axes = (_Axis(v), _Axis(omega))
        self.noise = (v.noise_sigma, omega.noise_sigma)
        self.rng = rng if self.noise != (0.0, 0.0) else None
        self.t = 0.0
        self.scalar = type(plant) is KinematicPlant and plant.integrator == "euler"
        # Standard normal draws taken from rng in blocks and used in order: the same values as
        # one standard_normal(2) per plant step (the Generator's stream is sequential), each
        # block one numpy call. The stream is the actuator's own: nothing else reads it.
        self._draws: list[float] = []
        self._next_draw = 0

    def reset(self, start: tuple[float, float, float]) -> PlantSample:
        for axis in self.axes:
            axis.y, axis.reference = 0.0, 0.0
            axis.commands.clear()
        self.t = 0.0
        return self.plant.reset(start)

    def velocity(self) -> tuple[float, float]:
        """The lag's (v, omega) now, noise-free."""
        return self.axes[0].y, self.axes[1].y

    def step(self, control: np.ndarray, dt: float) -> PlantSample:
        v_axis, w_axis = self.axes
        t = self.t
        v_axis.command(t, float(control[0]))
        w_axis.command(t, float(control[1]))
        pose = [float(c) for c in self.plant._state] if self.scalar else None  # type: ignore[attr-defined]
        sample, elapsed, first = None, 0.0, True
        while first or elapsed < dt - _EPS:
            first = False
            arrival = min(v_axis.next_arrival(t + elapsed), w_axis.next_arrival(t + elapsed)) - t
            h = arrival - elapsed if arrival < dt - _EPS else dt - elapsed  # exactly dt: no arrival
            v, w = self._velocities(max(h, 0.0))
            if pose is None:
                sample = self.plant.step(np.array((v, w)), max(h, 0.0))
            else:
                _euler(pose, v, w, max(h, 0.0))
            elapsed = arrival if arrival < dt - _EPS else dt
        self.t = t + dt
        if pose is not None:
            state = np.array(pose)
            self.plant._state = state  # type: ignore[attr-defined]
            return PlantSample(state.copy(), state.copy())
        assert sample is not None
        return sample

    def _velocities(self, h: float) -> tuple[float, float]:
        """The (v, omega) the plant drives over a piece of h with both references constant."""
        v_axis, w_axis = self.axes
        v, w = v_axis.advance(h), w_axis.advance(h)
        if self.rng is not None and (abs(v_axis.y) > _MOVING or abs(w_axis.y) > _MOVING):
            if self._next_draw >= len(self._draws):
                self._draws, self._next_draw = self.rng.standard_normal(_DRAW_BLOCK).tolist(), 0
            at = self._next_draw
            self._next_draw = at + 2
            v += self.noise[0] * self._draws[at]
            w += self.noise[1] * self._draws[at + 1]
        return v, w


def _euler(pose: list[float], v: float, w: float, h: float) -> None:
    """control.model.euler_step and the wrap, in place on [x, y, theta]: x + h (v cos theta), ..."""
    x, y, theta = pose
    pose[0] = x + h * (v * math.cos(theta))
    pose[1] = y + h * (v * math.sin(theta))
    pose[2] = _wrapped(theta + h * w)


def actuator_generator(spec: RunSpec) -> np.random.Generator:
    """The actuator noise's own stream: SeedSequence(spec.seed)'s third child, so the
    localisation and control streams (the first two, steering.noise_generators) keep their draws."""
    return np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(2,)))


def actuated(plant: PlantModel, spec: RunSpec) -> PlantModel:
    """`plant` behind the spec's actuator; the plant itself without one (the ideal actuator)."""
    actuator = spec.plant.actuator
    if actuator is None or isinstance(actuator, list):  # a run's spec holds one section
        return plant
    return ActuatedPlant(plant, actuator, actuator_generator(spec))


class ModelActuator:
    """The controller's picture of the actuator (controller.model_actuator): a noise-free twin
    fed with the same commands as the robot's. Before each solve it predicts, from the measured
    pose, where the robot will be once a new command can act (the model's largest transport
    delay on), with the command held meanwhile; the controller solves from that pose."""

    def __init__(self, actuator: Actuator):
        self.twin = ActuatedPlant(KinematicPlant(), actuator, None)
        self.horizon_s = max(axis.params.delay_s for axis in self.twin.axes)

    def reset(self, start: tuple[float, float, float]) -> None:
        self.twin.reset(start)

    def step(self, control: np.ndarray, dt: float) -> None:
        self.twin.step(control, dt)

    def predict(self, measured: np.ndarray, held: np.ndarray) -> np.ndarray:
        if self.horizon_s <= 0.0:
            return measured
        twin = copy.deepcopy(self.twin)
        twin.plant.reset(tuple(float(c) for c in measured[:3]))  # type: ignore[arg-type]
        predicted = twin.step(held, self.horizon_s).true
        return predicted


def model_actuator(spec: RunSpec) -> ModelActuator | None:
    """The controller's actuator model of the spec, None without one."""
    model = spec.controller.model_actuator
    return None if model is None else ModelActuator(model)
