"""MPPI: model predictive path integral control, vectorised NumPy.

Williams, Aldrich and Theodorou, "Model predictive path integral control: from theory to
parallel computation", J. Guidance, Control, and Dynamics 40(2), 2017; and Williams et al.,
"Information theoretic MPC for model-based reinforcement learning", ICRA 2017. Each step:
K perturbations eps ~ N(0, diag(sigma^2)) of the nominal sequence U (H x 2), clipped to the
input limits, are rolled out on the Euler unicycle; with S_k the rollout cost plus the
information-theoretic control term lambda * sum_t U_t^T Sigma^-1 eps_t, the new sequence is the
weighted mean of the samples with weights exp(-(S_k - min S) / lambda). Its first control is the
command; the sequence shifted by one control period warm-starts the next step.

The cost terms follow Nav2's MPPI critics (nav2_mppi_controller): goal (squared distance, and
heading near the goal), path (distance to the segment being followed), obstacle (a squared
penalty inside a margin around each keep-out circle, a large constant inside one) and
smoothness (squared control changes). The noise comes from the run's own generator, a child of
SeedSequence(spec.seed) that the plant's noise streams do not use: a run is bit-reproducible in
any process. The arithmetic is float32 over buffers preallocated per run (mppi_kernel.py).

A car-like vehicle (vehicle.model: bicycle) cannot turn tighter than its minimum radius: each
sample's omega is clipped to |omega| <= |v| tan(max_steering) / wheelbase, as is the plan.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import cast

import numpy as np

from ...scenario.controller_kinds import MppiParams
from ...scenario.spec import RunSpec
from ..interface import Decision, Observation, timed
from . import mppi_kernel as kernel
from .common import Segment, curvature_limit, start_segment

_F = np.float32


@dataclass
class MppiState:
    nominal: np.ndarray  # (2, H) float32: v and omega rows
    rng: np.random.Generator
    segment: Segment
    last_command: np.ndarray
    model_dt: float
    shift: int  # model steps per control period: how far the plan moves between steps
    workspace: kernel.Workspace  # this run's buffers, reused every step


def mppi_generator(seed: int) -> np.random.Generator:
    # Child 2 of the run's SeedSequence: children 0 and 1 are the plant's noise streams.
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(3)[2])


def limit_curvature(v: np.ndarray, omega: np.ndarray, kappa: float, scratch: np.ndarray) -> None:
    """omega <- clip(omega, -kappa |v|, kappa |v|), in place (the bicycle's turning radius)."""
    np.abs(v, out=scratch)
    scratch *= kappa
    np.minimum(omega, scratch, out=omega)
    np.negative(scratch, out=scratch)
    np.maximum(omega, scratch, out=omega)


class MPPI:
    """The MPPI baseline; one instance serves many runs (the run's state is MppiState)."""

    # Not replayable: compute() draws from the run's generator in place, so a step computed
    # again after the run would not see the noise it first saw.
    replayable = False

    def __init__(self, params: MppiParams):
        self.params = params

    def start(self, spec: RunSpec) -> MppiState:
        steps, model_dt = self.params.horizon_steps or spec.horizon, self.params.model_dt_s or spec.dt_s
        return MppiState(
            np.zeros((2, steps), _F),
            mppi_generator(spec.seed),
            start_segment(spec.start, np.array(spec.target)),
            np.zeros(2),
            model_dt,
            max(1, round(spec.dt_s / model_dt)),
            kernel.Workspace(self.params.samples, steps),
        )

    def compute(self, observation: Observation, state: object) -> Decision:
        return timed(self._step, observation, cast(MppiState, state))

    def _step(self, obs: Observation, state: MppiState) -> tuple[np.ndarray, MppiState, np.ndarray, float]:
        p, vehicle, ws = self.params, obs.vehicle, state.workspace
        nominal, kappa = state.nominal, curvature_limit(vehicle)
        kernel.gaussian(state.rng, ws.eps)
        limits = ((vehicle.v_min_mps, vehicle.v_max_mps), (-vehicle.omega_max_radps, vehicle.omega_max_radps))
        for channel, (sigma, (low, high)) in enumerate(zip(p.noise_sigma, limits)):
            np.multiply(ws.eps[channel], sigma, out=ws.u[channel])
            ws.u[channel] += nominal[channel][:, None]
            np.clip(ws.u[channel], low, high, out=ws.u[channel])
        if kappa is not None:
            limit_curvature(ws.u[0], ws.u[1], kappa, ws.a)
        np.subtract(ws.u, nominal[:, :, None], out=ws.eps)  # what was actually applied
        x0, y0, theta = obs.measured.tolist()
        theta0 = math.remainder(theta, math.tau)
        kernel.rollout(ws, theta0, state.model_dt)
        segment = state.segment.follow(obs.target)
        cost = self._cost(ws, obs, segment, (x0, y0), state.last_command)
        inverse_variance = np.array([1.0 / s**2 for s in p.noise_sigma], _F)[:, None]
        cost += np.einsum("ihk,ih->k", ws.eps, nominal * (p.temperature * inverse_variance))
        cost64 = cost.astype(float)
        weights = np.exp(-(cost64 - cost64.min()) / p.temperature)
        weights /= weights.sum()
        plan32 = np.einsum("ihk,k->ih", ws.u, weights.astype(_F))
        plan = plan32.T.astype(float)
        # In float64, on the limits themselves: float32's 0.6 is 0.60000002.
        np.clip(plan, [limits[0][0], limits[1][0]], [limits[0][1], limits[1][1]], out=plan)
        if kappa is not None:  # the weighted mean of feasible samples need not be (mixed signs of v)
            limit_curvature(plan[:, 0], plan[:, 1], kappa, np.empty(len(plan)))
        command = plan[0].copy()
        shift = min(state.shift, plan32.shape[1])
        shifted = np.concatenate([plan32[:, shift:], np.repeat(plan32[:, -1:], shift, axis=1)], axis=1)
        new_state = MppiState(shifted, state.rng, segment, command, state.model_dt, state.shift, ws)
        return command, new_state, plan, float(weights @ cost64)

    def _cost(
        self,
        ws: kernel.Workspace,
        obs: Observation,
        segment: Segment,
        origin: tuple[float, float],
        last: np.ndarray,
    ) -> np.ndarray:
        """Each sample's cost (samples,), float32: the critics summed over the rollout's steps."""
        p, target = self.params, obs.target
        x0, y0 = origin
        tx, ty, t_theta = target.tolist()
        dx, dy, acc = ws.a, ws.b, ws.acc
        np.subtract(ws.x, tx - x0, out=dx)
        np.subtract(ws.y, ty - y0, out=dy)
        np.multiply(dx, dx, out=acc)
        np.multiply(dy, dy, out=ws.c)
        acc += ws.c
        acc *= p.goal_weight
        if p.heading_weight:
            np.subtract(ws.heading[1:], math.remainder(t_theta, math.tau), out=ws.c)
            kernel.wrap_squared(ws.c, ws.d)
            ws.c *= p.heading_weight
            acc += ws.c
        if p.path_weight:
            ox, oy = segment.origin.tolist()
            kernel.add_segment_cost(ws, dx, dy, (ox - tx, oy - ty), p.path_weight)
        if len(obs.obstacles):
            relative = (obs.obstacles[:, :3] - (x0, y0, 0.0)).tolist()
            kernel.add_obstacle_cost(ws, relative, p.obstacle_margin_m, p.obstacle_weight, p.collision_cost)
        if p.smoothness_weight:
            kernel.add_smoothness_cost(ws, (float(last[0]), float(last[1])), p.smoothness_weight)
        return acc.sum(axis=0)


def mppi_factory(options: Mapping[str, object]) -> MPPI:
    return MPPI(MppiParams.model_validate(dict(options)))
