"""``pgsim analyze``: a recording in, ``analysis.json`` and six figures out. The command runs it, and so does
the live demo (:mod:`.demo`) for the report of the bag it recorded."""

from __future__ import annotations

import json
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, Literal

from .inputs import InputError, read_recording
from .outputs import StagedOutputs

__all__ = ["analyze_recording", "recorded_gear_set", "tacho_track", "tsa_options"]

SpeedSource = Literal["auto", "kinematics", "shafts", "tacho", "tachless"]  # limits.SPEED_SOURCES


def analyze_recording(source: Path, out: Path, *, topic: str | None = None, channel: str | None = None,
                      envelope_band: tuple[float, float] | str | None = None, gear_set: Callable[[Path], Any] | None = None,
                      print_json: bool = False, baseline: Path | None = None,
                      thresholds: Mapping[str, tuple[float, float]] | None = None,
                      z_limits: tuple[float, float] | None = None, speed: SpeedSource = "auto") -> int:
    """Analyse the recording ``source`` into the folder ``out`` (created if missing; written whole or not at all,
    :class:`~.outputs.StagedOutputs`): ``analysis.json``, ``baseline.json`` (this record's windows as a baseline,
    with a planetary gear set) and the figures of :func:`pg_analysis.figures.write_figures`; print a one-line
    summary (or, with ``print_json``, the document) and return 0.

    Parameters
    ----------
    source : Path
        A rosbag2 directory, ``.npz``, ``.csv`` or CWRU ``.mat``.
    out : Path
        Output folder.
    topic : str, optional
        Accel topic of a bag (default ``/pg_sim/accel``).
    channel : str, optional
        Channel to analyse (default: the first).
    envelope_band : (float, float), "psd" or "kurtogram", optional
        Envelope band (Hz) or its rule (:func:`pg_analysis.envelope.select_band`); default ``"psd"``.
    gear_set : callable, optional
        ``gear_set(source)``: the kinematics of the gear set, or None when it is unknown. Default: the gear set a
        pg_sim_ros bag records (:func:`pg_analysis.compare.recorded_kinematics`).
    print_json : bool
        Print ``analysis.json`` instead of the summary.
    baseline : Path, optional
        A healthy recording (analysed the same way, same channel) or a ``baseline.json``: the level is the
        deviation from it (:mod:`pg_analysis.baseline`).
    thresholds : mapping of str to (float, float), optional
        Absolute (WARN, ERROR) levels by indicator name, used without a baseline.
    z_limits : (float, float), optional
        ``|z|`` of WARN and ERROR against the baseline.
    speed : {"auto", "kinematics", "shafts", "tacho", "tachless"}
        Carrier angle of the synchronous averages (:func:`tsa_options`).

    Raises
    ------
    InputError
        The recording cannot be read (missing, unreadable, over a size limit) or analysed (too short, an unknown
        channel, non-finite samples, no signal); nothing is written.
    PgSimError
        Bad gear-set options (from ``gear_set``).
    """
    from pg_analysis.figures import write_figures
    from pg_analysis.offline import analyse

    with StagedOutputs() as outputs:
        folder = outputs.folder(out)
        record = read_recording(source, topic)
        kinematics = (gear_set or recorded_gear_set)(source)
        options = tsa_options(source, record, kinematics, speed)
        reference = None
        if baseline is not None:
            reference = _baseline(baseline, topic, channel or record.names[0], kinematics, speed, envelope_band)
        try:
            analysis = analyse(record, channel, kinematics=kinematics, envelope_band=envelope_band,
                               baseline=reference, thresholds=dict(thresholds) if thresholds else None,
                               z_limits=z_limits, **options)
            document = analysis.as_json()
            text = json.dumps(document, indent=2, allow_nan=False)
            learnt = analysis.baseline()
        except ValueError as exc:
            raise InputError(f"{source}: {exc}") from None
        (folder / "analysis.json").write_text(text + "\n")
        if learnt is not None:
            (folder / "baseline.json").write_text(json.dumps(learnt.as_json(), indent=2, allow_nan=False) + "\n")
        figures = write_figures(analysis, folder)
    if print_json:
        print(json.dumps(document))
    else:
        top = ", ".join(f"{p['hz']:.2f} Hz" for p in document["spectrum_peaks"][:3])
        undefined = document.get("undefined", [])
        flagged = f"; {len(undefined)} values undefined for this signal (null, listed under 'undefined')" \
            if undefined else ""
        alarm = document.get("alarm")
        level = "" if alarm is None else f"; level {alarm['level']}" + (
            f" ({alarm['worst']})" if alarm.get("worst") and alarm["level"] != "OK" else "")
        choice = document["envelope_band_choice"]
        band = "{:.0f}-{:.0f} Hz".format(*document["envelope_band"]) + (
            f" (kurtogram level {choice['level']:.1f}, kurtosis {choice['kurtosis']:.3g})"
            if choice["method"] == "kurtogram" else "")
        print(f"{analysis.channel}: {document['duration_s']:.2f} s at {analysis.fs:g} Hz, strongest lines {top}; "
              f"envelope band {band}{_rahmonic_summary(document.get('cepstrum'))}{level}; wrote {out / 'analysis.json'} and {len(figures)} figures{flagged}")
    return 0


def _rahmonic_summary(cepstrum: Mapping[str, Any] | None) -> str:
    """``; cepstrum: <period> rahmonic 1 <amplitude> (floor <floor>)`` for the period whose first rahmonic is the
    largest, or nothing without a cepstrum readout."""
    firsts = {name: entry["rahmonics"][0]["amplitude"] for name, entry in (cepstrum or {}).get("periods", {}).items()
              if entry["rahmonics"] and entry["rahmonics"][0]["amplitude"] is not None}
    if not firsts:
        return ""
    name = max(firsts, key=lambda k: abs(firsts[k]))
    floor = cepstrum["floor"] if cepstrum and cepstrum.get("floor") is not None else float("nan")
    return f"; cepstrum: {name} rahmonic 1 {firsts[name]:.3g} (floor {floor:.2g})"


def tsa_options(source: Path, record: Any, kinematics: Any, speed: SpeedSource, *,
                recorded: Mapping[str, Any] | None = None, shafts: Any = None) -> dict[str, Any]:
    """The ``carrier`` and ``housing_angles_deg`` arguments of :func:`pg_analysis.offline.analyse` for a
    recording: ``speed`` ``"kinematics"`` is the gear set's nominal speed (its phase from the bag's shaft stream
    when there is one), ``"shafts"`` the carrier angle of a bag's ``/pg_sim/shafts`` (one point per batch,
    smoothed), ``"tacho"`` the pulses of the tacho channel of a ``pgsim import`` bag (:func:`tacho_track`),
    ``"tachless"`` the mesh line's speed; ``"auto"`` takes the kinematics for a pg_sim_ros bag (its recorded
    configuration), the tacho for an imported bag that has one, and the mesh line for anything else. The housing
    sensors' angles come from a pg_sim_ros bag's configuration; without a measured carrier phase (no shaft stream)
    a housing channel is averaged without planet windows. ``recorded``: the configuration the recording holds,
    when the caller has it (a sweep case: the one it simulated), instead of reading and checking it again (a
    configuration module and half of scipy to import, the metadata to parse; the same values; and no tacho to
    look for: a ``pgsim import`` bag holds no configuration). ``shafts``: the
    bag's shaft stream (:class:`~pg_sim_ros.io.bags.JointStates`), when the caller has read it (a sweep case: in
    the same pass as the accelerations, :func:`~pg_sim_ros.io.bags.read_bag_streams`), instead of reading it
    again; None reads it from ``source``.

    Raises
    ------
    InputError
        ``shafts`` for a recording without a shaft stream, ``tacho`` for one without a tacho, a tacho without
        pulses or with a gear set that is not planetary.
    """
    from pg_analysis.offline import CarrierTrack

    if speed == "tacho" or (speed == "auto" and kinematics is not None and recorded is None
                            and _import_tacho(source) is not None):
        return {"carrier": tacho_track(source, kinematics), "housing_angles_deg": None}
    config = _recorded_config(source) if recorded is None else recorded
    housing = None if config is None else tuple(float(a) for a in config["sensors.housing_angles_deg"])
    if speed == "shafts":
        track = _carrier_track(source, record, shafts)
        return {"carrier": CarrierTrack(*track, "shaft stream (carrier)"), "housing_angles_deg": housing}
    if speed == "kinematics" or (speed == "auto" and config is not None and kinematics is not None):
        try:
            track = _carrier_track(source, record, shafts) if config is not None else None
        except InputError:  # a bag without a shaft stream (a live recording of the accelerations only)
            track = None
        if track is None:  # no phase: the housing windows would fall anywhere, so none
            return {"carrier": "kinematics", "housing_angles_deg": None}
        return {"carrier": CarrierTrack(*track, "shaft stream (carrier)", use="phase"),
                "housing_angles_deg": housing}
    return {"carrier": "tachless", "housing_angles_deg": None}  # no carrier phase: no planet windows


def _import_tacho(source: Path) -> dict[str, Any] | None:
    """The ``tacho`` of a ``pgsim import`` bag's description, None for any other recording."""
    from ..io.bags import read_custom_data
    from ..io.rig_import import IMPORT_KEY

    if not (source / "metadata.yaml").is_file():
        return None
    try:
        tacho = json.loads(read_custom_data(source).get(IMPORT_KEY, "{}")).get("tacho")
    except (ValueError, OSError, AttributeError):
        return None
    return tacho if isinstance(tacho, dict) else None


def tacho_track(source: Path, kinematics: Any) -> Any:
    """The carrier angle of a ``pgsim import`` bag's tacho (:data:`~pg_sim_ros.io.rig_import.TACHO_TOPIC`): its
    pulse times (:meth:`pg_analysis.speed.Tacho.pulse_times`) and the carrier angle at them, ``2 pi k /
    pulses_per_rev`` for a carrier tacho, that times ``f_c / f_s`` for a sun tacho (ring fixed), as a
    :class:`~pg_analysis.offline.CarrierTrack` interpolated between the pulses.

    Raises
    ------
    InputError
        A recording without a tacho, a tacho without pulses, a gear set that is not planetary with the ring fixed.
    """
    import numpy as np

    from pg_analysis.kinematics import PlanetaryKinematics
    from pg_analysis.offline import CarrierTrack
    from pg_analysis.speed import Tacho

    from ..io.bags import read_array_streams
    from ..io.rig_import import TACHO_TOPIC

    described = _import_tacho(source)
    if described is None:
        raise InputError(f"{source}: --speed tacho needs a bag imported with a tacho (pgsim import --tacho NAME)")
    if not isinstance(kinematics, PlanetaryKinematics) or kinematics.fixed != "ring":
        raise InputError(f"{source}: --speed tacho: the synchronous averages need a planetary gear set with the "
                         "ring fixed (--preset, --config or --set)")
    try:
        tacho = Tacho.from_dict(described)
        stream = read_array_streams(source, [TACHO_TOPIC])[TACHO_TOPIC]
        times = tacho.pulse_times(stream.data[:, 1], stream.data[:, 0])
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{source}: --speed tacho: {exc}") from None
    ratio = 1.0 if tacho.shaft == "carrier" else kinematics.carrier_hz / kinematics.sun_hz
    return CarrierTrack(times, ratio * tacho.angle_at_pulses(times.size),
                        f"tacho {tacho.channel}: {times.size} pulses, {tacho.pulses_per_rev} per revolution of the "
                        f"{tacho.shaft}", use="pulses")


def _recorded_config(source: Path) -> Any:
    """The configuration a pg_sim_ros bag or ``pgsim simulate --npz`` file records, else None."""
    from pg_analysis.compare import recorded_config

    from ..config import resolve_config

    try:
        if source.suffix == ".npz":
            import numpy as np

            with np.load(source) as data:
                if "config_json" not in data.files:
                    return None
                from pg_analysis.compare import flatten_config

                return resolve_config(None, overrides=flatten_config(json.loads(str(data["config_json"]))))
        return recorded_config(source)
    except (ValueError, KeyError, TypeError, OSError):  # refused with its reason by recorded_gear_set
        return None


def _carrier_track(source: Path, record: Any, shafts: Any = None) -> tuple[Any, Any]:
    """Times (s on the record's time axis) and wrapped carrier angles of a bag's shaft stream (``shafts`` when
    read already) or of a ``pgsim simulate --npz`` file's ``shaft`` array."""
    import numpy as np

    from ..io.bags import read_joint_states
    from ..io.streams import SHAFTS_TOPIC

    if source.suffix == ".npz":
        with np.load(source) as data:
            if "shaft" not in data.files:
                raise InputError(f"{source}: no shaft array")
            return np.asarray(data["time"], dtype=float), np.asarray(data["shaft"][:, 1], dtype=float)
    try:
        joints = read_joint_states(source, SHAFTS_TOPIC) if shafts is None else shafts
    except (ValueError, FileNotFoundError, OSError) as exc:
        raise InputError(f"{source}: --speed shafts needs the shaft stream {SHAFTS_TOPIC}: {exc}") from None
    if "carrier" not in joints.names or record.start_ns is None:
        raise InputError(f"{source}: {SHAFTS_TOPIC} has no 'carrier' joint or the record no segment start")
    times = (joints.stamps_ns - record.start_ns) / 1e9
    return np.asarray(times, dtype=float), joints.position[:, joints.names.index("carrier")]


def _baseline(path: Path, topic: str | None, channel: str, kinematics: Any, speed: SpeedSource,
              envelope_band: tuple[float, float] | str | None) -> Any:
    """The :class:`~pg_analysis.baseline.Baseline` of ``path``: a ``baseline.json``, or a healthy recording
    analysed like the record (same channel, gear set and speed source)."""
    from pg_analysis.baseline import Baseline
    from pg_analysis.offline import analyse

    if path.suffix == ".json":
        try:
            return Baseline.from_json(json.loads(path.read_text(encoding="utf-8")))
        except (OSError, ValueError, KeyError, TypeError, AttributeError) as exc:
            raise InputError(f"--baseline {path}: not a baseline.json ({type(exc).__name__}: {exc})") from None
    record = read_recording(path, topic, role="--baseline")
    try:
        learnt = analyse(record, channel, kinematics=kinematics, envelope_band=envelope_band,
                         **tsa_options(path, record, kinematics, speed)).baseline()
    except ValueError as exc:
        raise InputError(f"--baseline {path}: {exc}") from None
    if learnt is None:
        raise InputError(f"--baseline {path}: no synchronous averages (a baseline needs a planetary gear set)")
    return Baseline(learnt.stats, learnt.residual_variance, source=str(path), channel=channel)


def recorded_gear_set(source: Path) -> Any:
    """The gear set a pg_sim_ros bag records (:func:`pg_analysis.compare.recorded_kinematics`), None for other
    recordings.

    Raises
    ------
    InputError
        When the bag's stored configuration cannot be read or breaks a rule of the schema.
    """
    from pg_analysis.compare import recorded_kinematics

    try:
        return recorded_kinematics(source)
    except (ValueError, KeyError, TypeError) as exc:  # ConfigError included: the bag's, not the user's
        raise InputError(f"{source}: custom data pg_sim_ros.config: {' '.join(str(exc).split())}") from None
