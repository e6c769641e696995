"""The digital half of the virtual sensor's front end: band-limited resampling of the internal points to the
output samples.

A vibration DAQ samples far above its output rate behind a gentle analog filter and decimates digitally with a
sharp linear-phase filter (a sigma-delta converter's decimation chain). The solver does the same: the analog
Butterworth prefilter of :mod:`pg_sim_ros.simulation.sensors` is integrated with the model, the channels are
formed from its outputs at the solver's internal points (about four per output sample: uniform in the planet
rotation at constant speed, uniform in time along a speed schedule), and each output sample is the
convolution of those points with a low-pass kernel centred on its own time:

    y(t_k) = sum_j K((t_k + tau_a - t_j) f_s) (Delta_j f_s) p_j,
    K(u) = sinc(u) I0(beta sqrt(1 - (u / T)^2)) / I0(beta),  |u| <= T,

``Delta_j = (t_{j+1} - t_{j-1}) / 2`` the centred spacing of the points (the rectangle rule on a uniform
grid, the trapezoid rule where the spacing changes: second order there). ``K`` is a Kaiser-windowed sinc [1]_
with its cut-off at half the output rate (in output-sample units ``u``): pass band to ``0.4 f_s``, stop band from ``0.6 f_s``, ``beta`` and the half
length ``T`` from Kaiser's formulas for the stop-band attenuation (lengthened until the attenuation is met).
For points at exactly ``R`` per sample it is an FIR decimation by ``R``; for any other spacing the same
kernel, evaluated at the points' own times, is a band-limited resampler (the convolution integral by the
rectangle rule, exact for the band-limited signal up to the stop-band level). Centred ``tau_a`` later than the
output instant, it also takes back the analog prefilter's low-frequency group delay: sample ``k`` is the signal
*at* ``t_k = k / f_s``, so ground-truth times line up with the output. The kernel reaches ``T + tau_a f_s`` output
samples ahead (about 20 at 120 dB): the simulator integrates that far ahead of what it has delivered.

Before the first point the signal is taken as zero (the prefilter starts at rest).

References
----------
.. [1] J. F. Kaiser, "Nonrecursive digital filter design using the I0-sinh window function", Proc. IEEE Int.
   Symp. Circuits and Systems, 1974, pp. 20-23; A. V. Oppenheim, R. W. Schafer, Discrete-Time Signal
   Processing, 3rd ed., Pearson, 2010, Sec. 7.5.3 (the design formulas); J. O. Smith, "Digital Audio
   Resampling", https://ccrma.stanford.edu/~jos/resample/ (bandlimited interpolation by a tabulated kernel).
.. [2] C. W. Farrow, "A continuously variable digital delay element", Proc. IEEE Int. Symp. Circuits and
   Systems, 1988, pp. 2641-2645.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from numpy.typing import NDArray

__all__ = ["PASS_EDGE", "STOP_EDGE", "ResamplingKernel", "interpolate_cubic", "resample"]

#: Pass-band edge and stop-band edge as fractions of the output rate.
PASS_EDGE, STOP_EDGE = 0.4, 0.6
#: Kernel table intervals per output sample. Each holds the cubic Hermite interpolant of ``K`` (its values and
#: exact slopes at the two ends): error below ``h^4 max|K^(4)| / 384 = 2e-8`` of the peak for ``h = 1/128``,
#: and a table of 40 kB per 10 output samples of length, which stays in a core's cache (a linearly
#: interpolated table as accurate needs 64 times the points, and its reads miss the cache).
_TABLE_DENSITY = 128
#: Degree of the Farrow polynomials of uniform points (:meth:`ResamplingKernel.polynomial`).
_FARROW_DEGREE = 6


@dataclass(frozen=True)
class ResamplingKernel:
    """The low-pass kernel ``K(u)`` of the module notes, tabulated for the resampler.

    Attributes
    ----------
    half : float
        Half length ``T`` (output samples).
    beta : float
        Kaiser window parameter.
    delay : float
        Delay taken back (s): the analog prefilter's group delay.
    attenuation_db : float
        Stop-band attenuation it meets (dB) for points at ``ratio`` per output sample.
    sample_rate : float
        Output rate ``f_s`` (Hz).
    table : ndarray
        (N, 4) coefficients of ``K`` on the interval ``u = -T + (i + a) / density``, ``0 <= a < 1``:
        ``K = c0 + a (c1 + a (c2 + a c3))``; ``N = ceil(2 T density)``.
    density : int
        Table intervals per output sample.

    Examples
    --------
    >>> k = ResamplingKernel.design(12800.0, attenuation_db=100.0)
    >>> round(float(k.value(np.array([0.0]))[0]), 9), k.lookahead
    (1.0, 17)
    """

    half: float
    beta: float
    delay: float
    attenuation_db: float
    sample_rate: float
    table: NDArray[np.float64]
    density: int

    @classmethod
    def design(cls, sample_rate: float, *, attenuation_db: float = 120.0, delay: float = 0.0,
               ratio: float = 4.0) -> ResamplingKernel:
        """The kernel for output rate ``sample_rate`` (Hz) meeting ``attenuation_db`` for points at ``ratio``
        per output sample, taking back ``delay`` seconds.

        Raises
        ------
        ValueError
            For ``attenuation_db`` outside [40, 200] dB, a negative ``delay`` or a ``ratio`` below 1.2.
        """
        if not 40.0 <= attenuation_db <= 200.0:
            raise ValueError(f"resampling attenuation = {attenuation_db} dB must lie in [40, 200] dB")
        if not delay >= 0.0:
            raise ValueError(f"prefilter delay = {delay} s must be >= 0")
        if not ratio >= 1.2:
            raise ValueError(f"internal points per output sample = {ratio} must be >= 1.2 (the stop band starts at "
                             f"{STOP_EDGE} of the output rate)")
        design = attenuation_db + 2.0     # Kaiser's formulas fall short by about 2 dB at these lengths
        for _ in range(4):                # and by more above 140 dB: measure, and lengthen until met
            candidate = cls._kaiser(sample_rate, design, delay, attenuation_db)
            shortfall = candidate.stop_band_db(ratio) + attenuation_db
            if shortfall <= 0.0:
                return candidate
            design += shortfall + 1.0
        raise ValueError(f"no Kaiser resampling kernel reaches {attenuation_db} dB in double precision")

    @classmethod
    def _kaiser(cls, sample_rate: float, design: float, delay: float, attenuation_db: float) -> ResamplingKernel:
        beta = 0.1102 * (design - 8.7)
        width = 2.0 * math.pi * (STOP_EDGE - PASS_EDGE)   # transition width, rad per output sample
        half = (design - 7.95) / (2.285 * width) / 2.0    # Kaiser's length formula, halved (output samples)
        u = np.minimum(-half + np.arange(int(math.ceil(2.0 * half * _TABLE_DENSITY)) + 1) / _TABLE_DENSITY, half)
        value, slope = _kaiser_sinc(u, half, beta)
        h = 1.0 / _TABLE_DENSITY
        f0, f1, m0, m1 = value[:-1], value[1:], slope[:-1] * h, slope[1:] * h
        table = np.column_stack([f0, m0, 3.0 * (f1 - f0) - 2.0 * m0 - m1, 2.0 * (f0 - f1) + m0 + m1])
        return cls(half=half, beta=beta, delay=delay, attenuation_db=attenuation_db, sample_rate=sample_rate,
                   table=np.ascontiguousarray(table), density=_TABLE_DENSITY)

    @property
    def reach(self) -> float:
        """How far ahead of an output instant the kernel reads (s)."""
        return self.delay + self.half / self.sample_rate

    @property
    def lookahead(self) -> int:
        """Output samples the points must run ahead of the output."""
        return int(math.ceil(self.reach * self.sample_rate))

    def value(self, u: NDArray[np.float64]) -> NDArray[np.float64]:
        """``K(u)`` (output-sample units), interpolated as the resampler does (zero beyond ``|u| > T``)."""
        u = np.asarray(u, dtype=float)
        position = np.clip((u + self.half) * self.density, 0.0, None)
        i = np.minimum(position.astype(np.int64), self.table.shape[0] - 1)
        a = position - i
        c = self.table[i]
        out: NDArray[np.float64] = np.where(np.abs(u) <= self.half,
                                            c[..., 0] + a * (c[..., 1] + a * (c[..., 2] + a * c[..., 3])), 0.0)
        return out

    def polynomial(self, spacing: float) -> NDArray[np.float64]:
        """The weights of uniform points ``spacing`` output samples apart as polynomials of their offset (a
        Farrow structure [2]_): with the first point in reach ``half - (1 + nu) spacing / 2`` samples before an
        output instant, ``-1 <= nu < 1``, point ``n`` after it has weight
        ``K(half - ((1 + nu) / 2 + n) spacing) spacing = sum_p c[p, n] nu^(P - p)``.

        Degree ``P`` = :data:`_FARROW_DEGREE`; each tap is fitted by least squares on Chebyshev nodes of the
        offsets at which it is in reach (error below 1e-9 of the peak from 3 points per output sample on). The
        resampler evaluates it by Horner's rule, one vector operation per power, instead of a table look-up
        per point.

        Raises
        ------
        ValueError
            For ``spacing`` outside (0, 1].
        """
        if not 0.0 < spacing <= 1.0:
            raise ValueError(f"point spacing = {spacing} output samples must lie in (0, 1]")
        taps = int(math.floor(2.0 * self.half / spacing)) + 1
        nodes = 2 * _FARROW_DEGREE + 2
        chebyshev = 0.5 * (1.0 - np.cos(np.pi * (np.arange(nodes) + 0.5) / nodes))   # on [0, 1]
        reach = np.minimum(1.0, 2.0 * self.half / spacing - np.arange(taps))      # offsets mu = (1 + nu) / 2 in reach
        mu = reach[None, :] * chebyshev[:, None]                                  # (nodes, taps)
        value, _ = _kaiser_sinc(self.half - (mu + np.arange(taps)) * spacing, self.half, self.beta)
        out = np.empty((_FARROW_DEGREE + 1, taps))
        whole = reach == 1.0                # the taps in reach at every offset share one least-squares matrix
        vandermonde = np.vander(2.0 * chebyshev - 1.0, _FARROW_DEGREE + 1)
        out[:, whole] = np.linalg.lstsq(vandermonde, value[:, whole] * spacing, rcond=None)[0]
        for n in np.flatnonzero(~whole):    # the last ones, in reach for part of the offsets
            out[:, n] = np.polyfit(2.0 * mu[:, n] - 1.0, value[:, n] * spacing, _FARROW_DEGREE)
        return out

    def taps(self, ratio: float, offset: float = 0.0) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """The weights of points at ``ratio`` per output sample, the output instant ``offset`` points after point
        0: ``(K(u_j) / ratio, j)`` for the ``j`` within reach."""
        shift = self.delay * self.sample_rate * ratio + offset
        j = np.arange(math.floor(shift - self.half * ratio), math.ceil(shift + self.half * ratio) + 1)
        return self.value((shift - j) / ratio) / ratio, j

    def response(self, frequency: NDArray[np.float64], ratio: float = 4.0) -> NDArray[np.complex128]:
        """Frequency response at ``frequency`` (Hz) of points at ``ratio`` per output sample, relative to the
        output instant (about ``exp(2 pi i f delay)``: the advance)."""
        weights, j = self.taps(ratio)
        rate = ratio * self.sample_rate
        out: NDArray[np.complex128] = np.exp(2j * np.pi * np.outer(frequency, j) / rate) @ weights
        return out

    def stop_band_db(self, ratio: float) -> float:
        """Largest gain from the stop-band edge to the points' Nyquist frequency (dB), points at ``ratio`` per
        output sample (dense grid)."""
        nyquist = 0.5 * ratio * self.sample_rate
        grid = np.linspace(STOP_EDGE * self.sample_rate, nyquist, int(64 * self.half * ratio) + 64)
        return float(20.0 * np.log10(np.abs(self._uniform_response(grid[0], grid[1] - grid[0], grid.size,
                                                                    ratio)).max()))

    def _uniform_response(self, start: float, step: float, count: int, ratio: float) -> NDArray[np.complex128]:
        """:meth:`response` at ``start + m step`` (Hz), ``m < count``, by blocks of 64 frequencies: the phases
        of a block are those of the first block turned by one factor per point, so the sum is one matrix product
        (``exp`` of 64 + count / 64 rows instead of count)."""
        weights, j = self.taps(ratio)
        rate = ratio * self.sample_rate
        block = 64
        blocks = -(-count // block)
        inner = np.exp(2j * np.pi * np.outer(start + step * np.arange(block), j) / rate)        # (block, points)
        turns = np.exp(2j * np.pi * np.outer(step * block * np.arange(blocks), j) / rate)       # (blocks, points)
        out: NDArray[np.complex128] = (inner @ (turns * weights).T).T.reshape(-1)[:count]
        return out


@nb.njit(cache=True, nogil=True, fastmath={"reassoc", "contract"})
def resample(times, spacing, values, out_times, kernel, uniform, out):  # type: ignore[no-untyped-def]
    """``out[k, c] = sum_j K((out_times[k] - times[j]) fs) spacing[j] fs values[j, c]``.

    ``times`` (M,) increasing point times, ``spacing`` (M,) their spacing and ``out_times`` (K,) increasing output
    instants plus the kernel's delay, all in output samples (s times the output rate), relative to one origin;
    ``values`` (M, C); ``kernel`` the table of :class:`ResamplingKernel` as ``(table, half, density)``;
    ``uniform`` = ``(coefficients, d)``: :meth:`ResamplingKernel.polynomial` for the spacing ``d`` (degree
    :data:`_FARROW_DEGREE`), used for every output whose points in reach are all ``d`` apart (the table for the
    others). The points must cover ``out_times[k] +- half`` for every ``k``.

    The Farrow polynomials are evaluated by Horner's rule with the degree unrolled, and the dot products take the
    channels three at a time (each weight read once for three channels): 2x the plain loops.
    """
    table, half, density = kernel
    coefficients, d = uniform
    if coefficients.shape[0] != _FARROW_DEGREE + 1:
        raise ValueError("resample: the Farrow coefficients must be of degree _FARROW_DEGREE")
    taps = coefficients.shape[1]
    c0, c1, c2, c3 = coefficients[0], coefficients[1], coefficients[2], coefficients[3]
    c4, c5, c6 = coefficients[4], coefficients[5], coefficients[6]
    last = table.shape[0] - 1
    points, channels = values.shape
    columns = np.ascontiguousarray(values.T)          # one contiguous row per channel
    run = np.zeros(points + 1, dtype=np.int64)        # points from j on at the spacing d
    for j in range(points - 1, -1, -1):
        if spacing[j] == d:
            run[j] = run[j + 1] + 1
    weights = np.empty(points)
    j0 = 0
    j1 = 0
    for k in range(out_times.size):
        centre = out_times[k]
        while j0 < points and times[j0] < centre - half:
            j0 += 1
        j1 = max(j1, j0)
        while j1 < points and times[j1] <= centre + half:
            j1 += 1
        m = j1 - j0
        # uniform points through the whole reach (none missing before the first: the start of a run)
        if 0 < m <= taps and run[j0] >= m and times[j0] - d < centre - half and \
                abs(times[j1 - 1] - times[j0] - (m - 1) * d) < 1e-6 * d:
            nu = 2.0 * (half - (centre - times[j0])) / d - 1.0
            for n in range(m):                        # the Farrow polynomials (Horner)
                weights[n] = (((((c0[n] * nu + c1[n]) * nu + c2[n]) * nu + c3[n]) * nu + c4[n]) * nu
                              + c5[n]) * nu + c6[n]
        else:
            for j in range(j0, j1):                   # the kernel at every point in reach
                position = (centre - times[j] + half) * density
                i = min(int(position), last)
                a = position - i
                weights[j - j0] = (table[i, 0] + a * (table[i, 1] + a * (table[i, 2] + a * table[i, 3]))) * spacing[j]
        for c in range(0, channels, 3):               # then the dot products, three channels at a time
            first, second, third = columns[c], columns[min(c + 1, channels - 1)], columns[min(c + 2, channels - 1)]
            acc0 = 0.0
            acc1 = 0.0
            acc2 = 0.0
            for n in range(m):
                w = weights[n]
                acc0 += w * first[j0 + n]
                acc1 += w * second[j0 + n]
                acc2 += w * third[j0 + n]
            out[k, c] = acc0
            if c + 1 < channels:
                out[k, c + 1] = acc1
            if c + 2 < channels:
                out[k, c + 2] = acc2


@nb.njit(cache=True, nogil=True)
def interpolate_cubic(times, values, at, out):  # type: ignore[no-untyped-def]
    """Cubic Lagrange interpolation: ``out[k]`` from the ``values`` (M, C) at the increasing ``times`` (M,)
    through the two points before and the two after ``at[k]`` (fewer at the ends; exact at the points). Used
    for the shaft states, which are smooth between the observed internal points; ``at`` increasing."""
    points = times.size
    if points == 0:
        out[:] = 0.0
        return
    right = 0
    for k in range(at.size):
        while right < points and times[right] < at[k]:
            right += 1
        lo = min(max(right - 2, 0), max(points - 4, 0))
        hi = min(lo + 4, points)
        for c in range(values.shape[1]):
            out[k, c] = 0.0
        for a in range(lo, hi):
            weight = 1.0
            for b in range(lo, hi):
                if b != a:
                    weight *= (at[k] - times[b]) / (times[a] - times[b])
            for c in range(values.shape[1]):
                out[k, c] += weight * values[a, c]


def _i1_over_x(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``I1(x) / x`` (modified Bessel function of the first kind, order 1, over its argument) for ``0 <= x <= 50``
    by its power series ``sum_k (x^2 / 4)^k / (2 k! (k + 1)!)`` (Abramowitz & Stegun 9.6.10): positive terms, so
    no cancellation, and finite at 0 (1/2). Here rather than ``scipy.special.i1``: importing scipy.special costs
    0.13 s of every start-up, and the kernel needs only this."""
    quarter = 0.25 * np.asarray(x, dtype=float) ** 2
    term = np.full_like(quarter, 0.5)
    total = term.copy()
    for k in range(1, 200):
        term = term * quarter / (k * (k + 1))
        total += term
        if np.all(term <= 1e-17 * total):
            break
    return total


def _kaiser_sinc(u: NDArray[np.float64], half: float, beta: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``K(u)`` of the module notes and its exact slope ``dK/du``, for ``|u| <= half``."""
    x = beta * np.sqrt(np.clip(1.0 - (u / half) ** 2, 0.0, 1.0))
    i0_beta = np.i0(beta)
    window = np.i0(x) / i0_beta
    window_slope = -beta ** 2 * u / half ** 2 * _i1_over_x(x) / i0_beta
    sinc = np.sinc(u)
    sinc_slope = np.where(u != 0.0, (np.cos(np.pi * u) - sinc) / np.where(u != 0.0, u, 1.0), 0.0)
    return sinc * window, sinc_slope * window + sinc * window_slope
