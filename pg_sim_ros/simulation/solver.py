"""The streaming simulator: a configuration in, acceleration samples out, chunk by chunk.

:class:`Simulator` owns one run: the configuration and model in force, the integration engine
(:mod:`pg_sim_ros.simulation.engine`: internal points, about four per output sample, uniform in the planet
rotation at constant speed and in time along a speed schedule), the nominal motion, the noise generator and
the parameter schedules. Each call to :meth:`Simulator.advance` returns the next ``n`` output samples: the
channels resampled from the internal points by the band-limited kernel of
:mod:`pg_sim_ros.simulation.resampler` (which reaches about 21 samples ahead, so the engine runs that far ahead
of what has been delivered), the shafts interpolated between the points, the nominal motion at the sample
times. The result does not depend on how a run is cut into chunks.

:meth:`Simulator.update` applies a configuration change at the next sample to be delivered, all or nothing:
the engine rewinds to the last internal point at or before that sample's time and continues from there with the
new model (rebuilding only what the change touches: the TVMS for geometry, material, contact, roughness, fault,
load and TVMS settings; the transition tables for anything in the dynamics; the filter states and the
resampler's input when the channels change). The set-up of a configuration is
:mod:`pg_sim_ros.simulation.solver_setup`.

Speed: at constant speed, the internal points lie on a grid of the planet rotation with a whole number of them
per mesh period, so the affine system is periodic on the grid at every speed and is integrated through
transition maps, one per distinct block of a planet revolution (a healthy stretch repeats every mesh period);
whenever a mesh nears contact loss, RK4 runs directly. Both give the same numbers to 1e-9.

Varying speed (:meth:`Simulator.follow_speed`, and the speed part of :meth:`Simulator.ramp`): the sun speed
follows a piecewise-linear schedule and the nominal motion is its exact integral, so the mesh phase, the shaft
angles and the recorded speeds are those of the schedule and not of a staircase. The model's speed-dependent
terms (the frame rate ``Omega_c`` of the gyroscopic and centripetal matrices, the rate of the transmission error)
follow in steps, refreshed every ``interval`` samples with the mean speed of the next step. The motor supplies
the train's inertia torque ``J alpha_s`` on top of ``T_in``
(:attr:`pg_sim_ros.dynamics.model.DynamicModel.acceleration_load`); the carrier's load stays constant.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import SCHEMA, Config
from ..dynamics.model import DynamicModel
from ..gears.stiffness import TVMS_PREFIXES
from .changes import updated_config
from .chunk import SimulationChunk
from .engine import PointEngine, Segment, SimulationDiverged
from .resampler import interpolate_cubic, resample
from .schedules import Motion, Ramp, SpeedSchedule
from .sensors import noise_std
from .solver_setup import DIVERGENCE_FACTOR, SolverSetup

__all__ = ["PreparedChange", "SimulationDiverged", "Simulator"]

SPEED_KEY = "operating.sun_speed_rpm"

_DEFAULTS = {p.key: p.default for p in SCHEMA}


@dataclass(frozen=True)
class PreparedChange:
    """A validated configuration change with its model and solver set-up, ready for :meth:`Simulator.apply`."""

    base: Config
    config: Config
    touched: frozenset[str]
    model: DynamicModel | None
    setup: SolverSetup | None


class Simulator:
    """Streaming simulation of one configuration.

    Parameters
    ----------
    config : Config
        A validated configuration (:func:`pg_sim_ros.config.resolve_config`).
    model : DynamicModel, optional
        A model already built from ``config`` (saves the TVMS computation).

    Examples
    --------
    >>> from pg_sim_ros.config import resolve_config
    >>> sim = Simulator(resolve_config("paper-healthy", overrides={"solver.table_memory_mb": 0}))
    >>> chunk = sim.advance(64)
    >>> chunk.acceleration.shape, sim.channel_names[:2]
    ((64, 3), ('planet1_radial', 'planet1_tangential'))
    """

    def __init__(self, config: Config, model: DynamicModel | None = None) -> None:
        self._config = config
        self._model = model if model is not None else DynamicModel.from_values(config)
        setup = SolverSetup.build(config, self._model)
        self._spare: SolverSetup | None = None     # the set-up of the other grid, kept for a return to it
        x = np.zeros(setup.size)
        x[:self._model.dof] = self._model.static_state
        kin = self._model.kinematics
        motion = Motion(kin, t0=0.0, theta0=0.0, carrier0=0.0, sun0=0.0, hz=kin.sun_hz, rate=0.0)
        self._engine = PointEngine(Segment.start(0, setup, self._model, motion), x)
        self._engine.on_divergence = self._divergence_message
        self._delivered = 0          # samples returned so far
        self._recording = False      # whether the segment in force records [q, q'] (on the time grid)
        self._rng = np.random.default_rng(int(config["sensors.noise_seed"]))
        self._ramp: Ramp | None = None
        self._schedule: SpeedSchedule | None = None
        self._refresh_at = 0         # sample of the schedule's next refresh of the model

    # ------------------------------------------------------------------------------------------- properties
    @property
    def config(self) -> Config:
        """The configuration in force."""
        return self._config

    @property
    def model(self) -> DynamicModel:
        """The dynamic model in force."""
        return self._model

    @property
    def _setup(self) -> SolverSetup:
        return self._engine.segment.setup

    @property
    def sample_rate(self) -> float:
        """Output sample rate (Hz)."""
        return self._setup.sample_rate

    @property
    def substeps(self) -> float:
        """RK4 steps per output sample (on average)."""
        return self._setup.substeps

    @property
    def step(self) -> float:
        """Internal RK4 step (s)."""
        return self._setup.step

    @property
    def channel_names(self) -> tuple[str, ...]:
        """Acceleration channel names (m/s^2)."""
        return self._setup.layout.channel_names

    @property
    def channel_descriptions(self) -> tuple[str, ...]:
        """What each acceleration channel measures."""
        return self._setup.layout.channel_descriptions

    @property
    def time(self) -> float:
        """Time (s) of the next sample."""
        return self._delivered / self.sample_rate

    @property
    def samples_done(self) -> int:
        """Number of samples returned so far."""
        return self._delivered

    @property
    def uses_tables(self) -> bool:
        """Whether the transition tables are in use (constant speed, within ``solver.table_memory_mb``)."""
        return self._setup.use_tables and self._schedule is None

    @property
    def sun_acceleration(self) -> float:
        """Angular acceleration of the nominal sun motion now in force (rad/s^2; 0 at constant speed)."""
        return self._setup.sun_acceleration

    @property
    def speed_schedule_end(self) -> int | None:
        """Sample at which the speed schedule in progress (:meth:`follow_speed`) ends, or None."""
        return None if self._schedule is None else self._schedule.end

    def describe(self) -> dict[str, Any]:
        """Solver facts for logs and metadata: grid, step, highest natural frequency, path."""
        s = self._setup
        return {"sample_rate_hz": s.sample_rate, "grid": "rotation" if s.angle_grid else "time",
                "internal_points_per_sample": round(s.points_per_sample, 6), "rk4_steps_per_point": s.steps,
                "substeps": round(s.substeps, 6), "internal_step_s": s.step,
                "highest_natural_frequency_hz": s.omega_max / (2.0 * math.pi),
                "samples_per_planet_revolution": s.sample_rate / self._model.kinematics.planet_relative_hz,
                "transition_tables": s.use_tables, "table_block": s.block, "table_maps": int(s.map_theta.size),
                "table_build_s": round(self._engine.table_build_seconds, 3)}

    def build_tables(self) -> None:
        """Build every transition map now (all cores), instead of as the run first reaches them; a no-op
        without tables. A live stream calls it before it starts pacing."""
        s = self._setup
        if self.uses_tables:
            self._engine._tables(s, np.arange(s.map_theta.size, dtype=np.int64))

    # ------------------------------------------------------------------------------------------- stepping
    def advance(self, count: int, *, record_state: bool = False) -> SimulationChunk:
        """Return the next ``count`` samples.

        Parameters
        ----------
        count : int
            Number of samples (>= 0).
        record_state : bool
            Also return ``[q, q']`` at every sample (diagnostics; the run then goes on a time grid, by RK4).

        Raises
        ------
        SimulationDiverged
            When the state becomes non-finite or a mesh deflection runs away; nothing of the chunk is
            consumed, so a corrective :meth:`update` can resume from the same sample.
        """
        if count < 0:
            raise ValueError(f"count = {count} must be >= 0")
        parts = []
        remaining = count
        while True:
            until = self._apply_due()   # what is due now (a ramp step, a schedule refresh or end) is applied
            if remaining == 0:
                break
            take = min(remaining, until - self._delivered)
            parts.append(self._deliver(take, record_state))
            remaining -= take
        if len(parts) == 1:              # one piece (no ramp step or refresh inside): nothing to join
            return parts[0]
        return SimulationChunk.concatenate(parts) if parts else self._deliver(0, record_state)

    def _apply_due(self) -> int:
        """Apply the ramp step or schedule refresh due at the delivered sample; returns the sample of the next."""
        until = 2 ** 62
        if self._ramp is not None:
            values, step_until = self._ramp.step_at(self._delivered)
            self._update_keep(values)
            if step_until is None:
                self._ramp = None
            else:
                until = step_until
        schedule = self._schedule
        if schedule is not None:
            if self._delivered >= self._refresh_at:
                if self._delivered >= schedule.end:
                    self._schedule = None
                    self.apply(self._prepare({SPEED_KEY: schedule.final_rpm}, 0.0))
                    return until
                self._refresh_at = schedule.next_action(self._delivered)
                hz, rate = schedule.line(self._delivered)
                mean = hz + 0.5 * rate * (self._refresh_at - self._delivered) / schedule.sample_rate
                self.apply(self._prepare({SPEED_KEY: 60.0 * mean}, 2.0 * math.pi * rate), speed=(hz, rate))
            until = min(until, self._refresh_at)
        return until

    def _deliver(self, count: int, record: bool) -> SimulationChunk:
        """Deliver ``count`` samples: integrate until the kernel's reach past them is held, resample the channels,
        interpolate the shafts, and add the nominal motion."""
        if record != self._recording:
            self._recording = record
            self._restart(record)
        engine = self._engine
        s = self._setup
        fs = s.sample_rate
        k0 = self._delivered
        kernel = s.kernel
        t_out = (k0 + np.arange(count)) / fs
        if count:
            engine.extend_to((k0 + count - 1) / fs + kernel.reach, record=record)
        acceleration = np.empty((count, len(s.layout.channel_names)))
        weights = engine.spacing * fs   # centred: second order where the spacing changes (a new grid, a bridge)
        weights[1:] = 0.5 * (weights[1:] + weights[:-1])
        resample(engine.t * fs - k0, weights, engine.values, np.arange(count) + kernel.delay * fs,
                 (kernel.table, kernel.half, kernel.density), (s.farrow, s.dt * fs), acceleration)
        observed = engine.observed
        obs_t = engine.t[observed]
        coords = np.empty((count, 4))
        interpolate_cubic(obs_t, engine.state[observed, :4], t_out, coords)
        state = np.empty((count if record else 0, 2 * self._model.dof))
        if record:
            interpolate_cubic(obs_t, engine.record[observed], t_out, state)
        nearest = np.minimum(np.searchsorted(engine.t, t_out), max(engine.t.size - 1, 0))
        fast = engine.fast[nearest] if engine.t.size else np.zeros(count, dtype=np.bool_)
        theta, nominal, sun_acceleration = self._nominal(t_out)
        shaft = self._shafts(coords, nominal)
        if s.layout.noise_density > 0.0 and count:
            acceleration = acceleration + noise_std(s.layout.noise_density, fs) * \
                self._rng.standard_normal(acceleration.shape)
        self._delivered += count
        engine.trim(self._delivered / fs + kernel.delay - (kernel.half + 4.0) / fs)
        return SimulationChunk(time=t_out, acceleration=acceleration, shaft=shaft, fast=fast, state=state,
                               planet_rotation=theta, nominal_shaft=nominal, sun_acceleration=sun_acceleration)

    def _nominal(self, times: NDArray[np.float64]) -> tuple[NDArray[np.float64], ...]:
        """Planet rotation, nominal shafts (:data:`~pg_sim_ros.simulation.chunk.SHAFT_CHANNELS`) and sun
        acceleration at ``times``, from the motions of the segments holding them."""
        engine = self._engine
        theta = np.empty(times.size)
        nominal = np.empty((times.size, 4))
        acceleration = np.empty(times.size)
        for segment, rows in engine.segment_runs(times):
            phase = segment.motion.at(times[rows])
            theta[rows] = phase.theta
            for column, values in enumerate((phase.sun, phase.carrier, phase.sun_hz, phase.carrier_hz)):
                nominal[rows, column] = 2.0 * math.pi * values
            acceleration[rows] = phase.sun_acceleration
        return theta, nominal, acceleration

    def _shafts(self, coords: NDArray[np.float64], nominal: NDArray[np.float64]) -> NDArray[np.float64]:
        """Shaft angles and speeds: the nominal motion (:data:`~pg_sim_ros.simulation.chunk.SHAFT_CHANNELS`) plus
        the vibratory rotation ``u / r``."""
        params = self._model.params
        r_c, r_s = params.carrier.base_radius, params.sun.base_radius
        two_pi = 2.0 * math.pi
        out = np.empty((coords.shape[0], 4))
        np.mod(nominal[:, 0] + coords[:, 0] / r_s, two_pi, out=out[:, 0])
        np.mod(nominal[:, 1] + coords[:, 1] / r_c, two_pi, out=out[:, 1])
        out[:, 2] = nominal[:, 2] + coords[:, 2] / r_s
        out[:, 3] = nominal[:, 3] + coords[:, 3] / r_c
        return out

    def _divergence_message(self, point: int) -> str:
        cfg = self._config
        notable = ("operating.sun_speed_rpm", "operating.input_torque", "contact.model", "roughness.preset",
                   "fault.type", "solver.max_phase_per_step")
        in_force = {k: v for k, v in cfg.items() if k in notable or v != _DEFAULTS[k]}
        segment = self._engine.segment
        when = float(segment.times(np.array([point - segment.first]))[0])
        return (f"simulation diverged by t = {when:.6f} s (internal point {point}): non-finite state or a mesh "
                f"deflection beyond {DIVERGENCE_FACTOR:g} x its static value; internal step {self.step:.3e} s "
                f"({self.substeps:.3g} RK4 steps per sample, highest natural frequency "
                f"{self._setup.omega_max / (2 * math.pi):.0f} Hz); parameters in force: "
                + ", ".join(f"{k}={v}" for k, v in in_force.items())
                + ". Lower solver.max_phase_per_step, or check the changed stiffness, mass and damping values.")

    # -------------------------------------------------------------------------------------------- segments
    def _cut(self, lead: float = 0.0) -> tuple[int, float, Motion]:
        """Rewind the engine to the last internal point at or before ``lead`` seconds before the next sample to
        be delivered; returns that point, its time and the nominal motion in force there."""
        engine = self._engine
        segment = engine.segment
        target = self._delivered / self.sample_rate - lead
        if engine.computed == segment.first and not engine.t.size:
            point = engine.computed
        else:
            point = engine.rewind_to(target)
        when = float(segment.times(np.array([point - segment.first]))[0])
        return point, when, segment.motion

    def _continue(self, point: int, when: float, motion: Motion, setup: SolverSetup, model: DynamicModel,
                  state: NDArray[np.float64], speed: tuple[float, float] | None = None) -> None:
        """Start the segment of ``setup`` and ``model`` at ``point`` (time ``when``), the nominal motion going on
        from ``motion`` at the new speed ``speed`` = (Hz at ``when``, Hz/s) (default the configuration's)."""
        phase = motion.at(np.array([when]))
        kin = model.kinematics
        hz, rate = speed if speed is not None else (kin.sun_hz, 0.0)
        new = Motion(kin, t0=when, theta0=float(phase.theta[0]), carrier0=float(phase.carrier[0]),
                     sun0=float(phase.sun[0]), hz=hz, rate=rate)
        self._engine.start_segment(Segment.start(point, setup, model, new), state)

    def _restart(self, record: bool) -> None:
        """Go on from the delivered sample with the same configuration on the grid ``record`` asks for (time)."""
        angle_grid = not record and self._schedule is None and self._setup.sun_acceleration == 0.0
        if angle_grid == self._setup.angle_grid:
            return
        current = self._setup
        # a recording segment starts two observed points early: the state of the first samples is interpolated
        # from points of its own (cubic, two on either side)
        point, when, motion = self._cut(2.5 * current.stride * current.dt if record else 0.0)
        setup = self._spare if self._spare is not None and self._spare.angle_grid == angle_grid else \
            SolverSetup.build(self._config, self._model, current.sun_acceleration, angle_grid=angle_grid)
        self._spare = current
        speed = (motion.hz + motion.rate * (when - motion.t0), motion.rate)
        self._continue(point, when, motion, setup, self._model, self._engine.x, speed)

    # -------------------------------------------------------------------------------------------- changes
    def update(self, changes: Mapping[str, Any]) -> Config:
        """Apply configuration ``changes`` at the next sample to be delivered, without restarting the run.

        The new configuration, model and solver set-up are built completely before anything is replaced, so
        a rejected change (:class:`~pg_sim_ros.errors.ConfigError`, :class:`~pg_sim_ros.errors.ModelError`)
        leaves the simulator as it was. The mechanical state carries over (a new planet count restarts from
        the new static equilibrium); the filter states carry over unless the channels change; the shaft
        angles and the planet rotation continue from where they are.

        A ramp in progress (:meth:`ramp`) is cancelled, and so is a speed schedule (:meth:`follow_speed`) when
        ``changes`` set ``operating.sun_speed_rpm``; other changes leave the schedule running.

        Returns
        -------
        Config
            The configuration now in force.
        """
        self._ramp = None
        return self._update_keep(changes)

    def _update_keep(self, changes: Mapping[str, Any]) -> Config:
        """:meth:`update` without cancelling a ramp (its own steps)."""
        if self._schedule is not None and SPEED_KEY in changes:
            self._schedule = None
            return self.apply(self._prepare(changes, 0.0))
        if self._schedule is not None:
            hz, rate = self._schedule.line(self._delivered)
            return self.apply(self._prepare(changes, self.sun_acceleration), speed=(hz, rate))
        return self.apply(self._prepare(changes, self.sun_acceleration))

    def ramp(self, changes: Mapping[str, float], duration: float, *, interval: int = 256) -> Config:
        """Move numeric parameters linearly to new values over ``duration`` seconds, from the next sample on.

        The sun speed (``operating.sun_speed_rpm``) follows the ramp exactly, with the inertia torque of the
        train's acceleration (:meth:`follow_speed`); the other parameters (e.g. ``operating.input_torque``) move
        in :meth:`update` steps every ``interval`` samples (20 ms at 12.8 kHz by default). The target
        configuration is validated first, so an invalid ramp changes nothing. Load steps rebuild the
        load-dependent TVMS, which makes load ramps slow (about 0.1 s of computation per step).

        Returns
        -------
        Config
            The configuration at the end of the ramp.
        """
        if not duration > 0.0:
            raise ValueError(f"ramp duration = {duration!r} s must be > 0")
        if interval < 1:
            raise ValueError(f"ramp interval = {interval} must be >= 1 sample")
        if self._schedule is not None:
            raise ValueError("a speed schedule (follow_speed) is in progress: update operating.sun_speed_rpm to "
                             "end it before starting a ramp")
        target = self._config.updated(changes)
        start = {}
        for key in changes:
            if isinstance(target[key], (str, tuple)):
                raise ValueError(f"{key} = {target[key]!r} cannot be ramped: only numeric parameters can")
            start[key] = float(self._config[key])
        others = {k: v for k, v in start.items() if k != SPEED_KEY}
        if SPEED_KEY in changes:
            self.follow_speed([0.0, duration], [start[SPEED_KEY], float(target[SPEED_KEY])])
        self._ramp = Ramp(start=others, target={k: float(target[k]) for k in others}, first=self._delivered,
                          samples=max(1, round(duration * self.sample_rate)), interval=interval,
                          integers={k for k in others if isinstance(target[k], int)}) if others else None
        return target

    def follow_speed(self, times: Sequence[float], speeds_rpm: Sequence[float], *, interval: int = 512) -> None:
        """Let the sun speed follow a piecewise-linear schedule from the current sample on.

        The speed is linear in time between breakpoints, steps where two breakpoints share a time and, from the
        last breakpoint on, stays at its speed (the configuration then holds it). The nominal motion is the exact
        integral of this speed, and the motor supplies the inertia torque of the acceleration (module notes);
        the model's speed-dependent terms are refreshed every ``interval`` samples and at every breakpoint. The
        TVMS tables in force are kept (RK4 runs on a time grid until the end). A ramp in progress is cancelled;
        :meth:`update` of ``operating.sun_speed_rpm`` ends the schedule early.

        Parameters
        ----------
        times : sequence of float
            Breakpoint times from now (s), nondecreasing, starting at 0; rounded to whole samples.
        speeds_rpm : sequence of float
            Sun speed at each breakpoint (r/min), each allowed for ``operating.sun_speed_rpm``.
        interval : int
            Samples between refreshes of the speed-dependent terms (>= 1; 512 = 40 ms at 12.8 kHz).

        Raises
        ------
        ConfigError
            A speed outside the range of ``operating.sun_speed_rpm`` (nothing changes).
        ValueError
            Times that do not start at 0 or decrease, unequal lengths, or ``interval`` < 1.
        """
        t = np.asarray(times, dtype=float)
        rpm = np.asarray(speeds_rpm, dtype=float)
        if t.ndim != 1 or t.shape != rpm.shape or t.size < 1:
            raise ValueError(f"follow_speed needs as many speeds as times (>= 1), got {t.shape} and {rpm.shape}")
        if t[0] != 0.0 or np.any(np.diff(t) < 0.0) or not np.all(np.isfinite(t)):
            raise ValueError(f"follow_speed times must start at 0 and never decrease, got {t.tolist()[:8]} s")
        if interval < 1:
            raise ValueError(f"follow_speed interval = {interval} must be >= 1 sample")
        for value in (rpm.min(), rpm.max()):
            self._updated({SPEED_KEY: float(value)})
        self._ramp = None
        self._schedule = SpeedSchedule(samples=self._delivered + np.round(t * self.sample_rate).astype(np.int64),
                                       hz=rpm / 60.0, sample_rate=self.sample_rate, interval=interval,
                                       final_rpm=float(rpm[-1]))
        self._refresh_at = self._delivered

    def prepare(self, changes: Mapping[str, Any]) -> PreparedChange:
        """Validate ``changes`` and build everything they need, without touching the run (first phase of
        :meth:`update`; a ROS node calls it from its on-set-parameters callback).

        Raises
        ------
        ConfigError, ModelError
            When the change is invalid; the simulator is unchanged.
        """
        return self._prepare(changes, self.sun_acceleration)

    def _prepare(self, changes: Mapping[str, Any], sun_acceleration: float) -> PreparedChange:
        """:meth:`prepare` with the nominal sun acceleration (rad/s^2) of the new set-up; the TVMS are kept
        unless the change touches what they depend on. A set-up with an acceleration, or for a run that records
        its state, is on the time grid."""
        config, touched = self._updated(changes)
        angle_grid = sun_acceleration == 0.0 and not self._recording
        if not touched and sun_acceleration == self.sun_acceleration and angle_grid == self._setup.angle_grid:
            return PreparedChange(base=self._config, config=config, touched=touched, model=None, setup=None)
        model = self._model
        if touched:
            reuse = not any(k.startswith(TVMS_PREFIXES) for k in touched)
            model = DynamicModel.from_values(config, self._model.tables if reuse else None)
        return PreparedChange(base=self._config, config=config, touched=touched, model=model,
                              setup=SolverSetup.build(config, model, sun_acceleration, angle_grid=angle_grid))

    def _updated(self, changes: Mapping[str, Any]) -> tuple[Config, frozenset[str]]:
        """:func:`updated_config` of the configuration in force."""
        return updated_config(self._config, changes)

    def apply(self, prepared: PreparedChange, *, speed: tuple[float, float] | None = None) -> Config:
        """Put a change from :meth:`prepare` in force at the next sample (second phase of :meth:`update`);
        ``speed`` (sun Hz at that sample, Hz/s) is the nominal motion's along a schedule.

        A change prepared against another configuration than the one now in force is prepared again first.
        """
        if prepared.base is not self._config:
            prepared = self.prepare({k: prepared.config[k] for k in prepared.touched})
        if prepared.model is None or prepared.setup is None:
            return self._config
        config, model, setup = prepared.config, prepared.model, prepared.setup
        point, when, motion = self._cut()
        old_setup, old_dof, old_x = self._setup, self._model.dof, self._engine.x
        x = np.zeros(setup.size)
        if model.dof == old_dof:
            x[:2 * old_dof] = old_x[:2 * old_dof]
        else:
            x[:model.dof] = model.static_state
        if setup.filters_like(old_setup):
            x[2 * model.dof:] = old_x[2 * old_dof:]
        if speed is not None:
            speed = (speed[0] + speed[1] * (when - self._delivered / self.sample_rate), speed[1])
        self._config, self._model, self._spare = config, model, None
        self._continue(point, when, motion, setup, model, x, speed)
        if not setup.resamples_like(old_setup):
            self._engine.restart_channels()
        if "sensors.noise_seed" in prepared.touched:
            self._rng = np.random.default_rng(int(config["sensors.noise_seed"]))
        return config
