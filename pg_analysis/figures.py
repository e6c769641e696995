"""PNG figures of an offline analysis (:class:`~pg_analysis.offline.Analysis`), the ones ``pgsim analyze`` writes.

``waveform.png`` (with the expected fault impacts marked), ``spectrum.png`` (mesh harmonics and fault lines
annotated), ``zoom_low.png`` (0-120 Hz with n f_pc), ``zoom_mesh3.png`` (around the 3rd mesh harmonic, like
the paper's Fig. 11c-d), ``spectrogram.png`` and ``envelope.png``. Plotting is kept out of the numerical
modules.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .kinematics import PlanetaryKinematics
from .offline import Analysis

__all__ = ["write_figures"]


def write_figures(analysis: Analysis, out: Path) -> list[Path]:
    """Write the figures of ``analysis`` into the folder ``out``; returns their paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from scipy.signal import spectrogram

    out.mkdir(parents=True, exist_ok=True)
    a, kin = analysis, analysis.kinematics
    planetary = kin if isinstance(kin, PlanetaryKinematics) else None
    title = f"{a.channel} ({a.x.size / a.fs:.2f} s at {a.fs:g} Hz)"
    paths = []

    def save(fig: plt.Figure, name: str) -> None:
        fig.tight_layout()
        path = out / name
        fig.savefig(path, dpi=110)
        plt.close(fig)
        paths.append(path)

    fig, ax = plt.subplots(figsize=(10, 3.5))
    shown = slice(0, min(a.x.size, int(round(1.2 * a.fs))))
    t = a.t[shown] - a.t[0]
    ax.plot(t, a.x[shown], lw=0.5)
    if planetary is not None:
        interval = planetary.fault_interval_s
        first = t[np.argmax(np.abs(a.x[shown][: max(1, int(interval * a.fs))]))]
        for k in range(int((t[-1] - first) / interval) + 1):
            ax.axvline(first + k * interval, color="tab:red", lw=0.8, ls="--",
                       label="fault impact period" if k == 0 else None)
        ax.legend(loc="upper right")
    ax.set(xlabel="time (s)", ylabel="acceleration (m/s²)", title=f"waveform, {title}")
    save(fig, "waveform.png")

    def spectrum_axes(lo: float, hi: float, name: str, heading: str, marks: dict[str, float]) -> None:
        fig, ax = plt.subplots(figsize=(10, 3.8))
        band = (a.freqs >= lo) & (a.freqs <= hi)
        plotted = np.maximum(a.amplitude[band], 1e-15)
        ax.set_yscale("log")
        if plotted.size and plotted.max() <= 1.000001 * plotted.min():   # a flat spectrum: a decade either side
            ax.set_ylim(plotted[0] / 10.0, plotted[0] * 10.0)
        ax.plot(a.freqs[band], plotted, lw=0.6)
        top = float(np.max(a.amplitude[band])) if band.any() else 1.0
        for label, hz in marks.items():
            if lo <= hz <= hi:
                ax.axvline(hz, color="tab:orange", lw=0.6, alpha=0.7)
                ax.text(hz, top, label, rotation=90, fontsize=7, va="top", ha="right")
        ax.set(xlabel="frequency (Hz)", ylabel="amplitude (m/s², peak)", title=f"{heading}, {title}",
               xlim=(lo, hi))
        save(fig, name)

    lines = kin.characteristic_lines(max_mesh_harmonic=int(0.5 * a.fs // kin.mesh_hz), fault_harmonics=6) \
        if kin is not None else {}
    harmonics = {k: v for k, v in lines.items() if k.endswith("f_m") or k == "f_m"}
    spectrum_axes(0.0, 0.5 * a.fs, "spectrum.png", "amplitude spectrum", harmonics)
    faults = {k: v for k, v in lines.items() if "f_pc" in k and "f_m" not in k}
    spectrum_axes(0.0, 120.0, "zoom_low.png", "low-frequency zoom", faults)
    if planetary is not None:
        centre, spacing = 3 * planetary.mesh_hz, planetary.planet_fault_hz
        sides = {f"3f_m{n:+d}f_pc": centre + n * spacing for n in range(-8, 9) if n}
        spectrum_axes(centre - 8.5 * spacing, centre + 8.5 * spacing, "zoom_mesh3.png",
                      "zoom around 3 f_m", {"3f_m": centre, **sides})

    fig, ax = plt.subplots(figsize=(10, 4))
    nperseg = min(2048, a.x.size // 4)
    f, tt, power = spectrogram(a.x, fs=a.fs, nperseg=nperseg, noverlap=nperseg // 2)
    mesh = ax.pcolormesh(tt, f, 10 * np.log10(np.maximum(power, 1e-30)), shading="auto", cmap="viridis")
    fig.colorbar(mesh, ax=ax, label="PSD (dB re 1 (m/s²)²/Hz)")
    ax.set(xlabel="time (s)", ylabel="frequency (Hz)", title=f"spectrogram, {title}")
    save(fig, "spectrogram.png")

    fig, ax = plt.subplots(figsize=(10, 3.8))
    band = (a.envelope_freqs > 0) & (a.envelope_freqs <= min(500.0, 0.5 * a.fs))
    ax.plot(a.envelope_freqs[band], a.envelope_amplitude[band], lw=0.7)
    for label, hz in faults.items():
        if hz <= 500.0:
            ax.axvline(hz, color="tab:red", lw=0.6, ls=":")
    lo, hi = a.envelope_band
    ax.set(xlabel="frequency (Hz)", ylabel="envelope amplitude (m/s²)",
           title=f"envelope spectrum, band {lo:.0f}-{hi:.0f} Hz, {title}")
    save(fig, "envelope.png")
    return paths
