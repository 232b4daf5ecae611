"""The result of a dynamic run, and persisting and post-processing it: Parquet time series with the run's
settings, spectra.

The Parquet file holds one row per sample: ``time`` [s], ``force/<pair>/<set>`` [N], ``acceleration/<body>``
[m/s^2], ``bearing_force/<body>`` [N], ``speed_fluctuation/<body>`` [rad/s]. Its schema metadata key
``tribodyn`` holds the JSON of the settings, the static mesh forces, the mesh frequency, the summary and the
run's responses (:mod:`dynamics.responses`; NaN written as null).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["SimulationResult", "BENCH_NYQUIST_HZ", "lowpass", "Spectrum", "spectrum", "result_frame",
           "write_result", "read_result", "METADATA_KEY", "meta_responses"]

METADATA_KEY = b"tribodyn"
BENCH_NYQUIST_HZ = 9600.0  #: half the 19.2 kHz sampling rate of the seed's test bench (section 5) [Hz]


def result_frame(result):
    """The time series of a :class:`~dynamics.simulate.SimulationResult` as a pandas DataFrame."""
    import pandas as pd

    columns = {"time": result.time}
    for i, name in enumerate(result.mesh_names):
        columns[f"force/{name}"] = result.mesh_force[:, i]
    for group, values in (("acceleration", result.acceleration), ("bearing_force", result.bearing_force),
                          ("speed_fluctuation", result.speed_fluctuation)):
        for body, series in values.items():
            columns[f"{group}/{body}"] = series
    return pd.DataFrame(columns)


def write_result(result, path: str | Path) -> Path:
    """Write a run to Parquet (atomically), with settings and summary in the schema metadata."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(result_frame(result), preserve_index=False)
    meta = {
        "summary": result.summary(),
        "mesh_names": list(result.mesh_names),
        "static_mesh_force": result.static_mesh_force.tolist(),
        "mesh_frequency": result.mesh_frequency,
        "responses": meta_responses(result),
    }
    table = table.replace_schema_metadata({**(table.schema.metadata or {}),
                                           METADATA_KEY: json.dumps(meta, default=float).encode()})
    fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".parquet.tmp")
    try:
        with os.fdopen(fd, "wb") as handle:
            pq.write_table(table, handle)
            handle.flush()
            os.fsync(handle.fileno())  # on disk before the rename: a crash leaves the old file or the new, whole
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def meta_responses(result) -> dict | None:
    """The run's responses as the Parquet metadata and the summary hold them (NaN as None, JSON null)."""
    if result.responses is None:
        return None
    return {k: (None if isinstance(v, float) and math.isnan(v) else v) for k, v in result.responses.items()}


def read_result(path: str | Path):
    """Read a run written by :func:`write_result`: (DataFrame, metadata dict)."""
    import pyarrow.parquet as pq

    with pq.ParquetFile(path) as source:  # decoded in this thread: no Arrow pool task outlives the read
        table = source.read(use_threads=False)
    meta = json.loads(table.schema.metadata[METADATA_KEY])
    return table.to_pandas(use_threads=False), meta


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum of a signal's fluctuation (Hann window, amplitude-corrected)."""

    frequency: np.ndarray  #: [Hz]
    amplitude: np.ndarray  #: signal units
    harmonics: np.ndarray  #: mesh-frequency harmonics inside the band [Hz]

    def harmonic_amplitudes(self) -> np.ndarray:
        """Amplitude at the bin nearest to each mesh harmonic."""
        df = self.frequency[1] - self.frequency[0]
        idx = np.rint(self.harmonics / df).astype(int).clip(0, self.frequency.size - 1)
        return self.amplitude[idx]


def spectrum(signal: np.ndarray, dt: float, mesh_frequency: float, n_harmonics: int = 10) -> Spectrum:
    """Amplitude spectrum of ``signal - mean`` sampled every ``dt`` [s], with the mesh harmonics marked."""
    x = np.asarray(signal, dtype=float)
    if x.size < 8:
        raise ValueError(f"signal must have at least 8 samples for a spectrum, {x.size} were given")
    if not dt > 0:
        raise ValueError(f"dt must be positive, {dt!r} was given")
    window = np.hanning(x.size)
    amp = 2 * np.abs(np.fft.rfft((x - x.mean()) * window)) / window.sum()
    freq = np.fft.rfftfreq(x.size, dt)
    harmonics = mesh_frequency * np.arange(1, n_harmonics + 1)
    return Spectrum(freq, amp, harmonics[harmonics < freq[-1]])


def lowpass(signal: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """Ideal (FFT brick-wall) low-pass of a sampled signal [signal units]; dt [s], cutoff [Hz]."""
    x = np.asarray(signal, dtype=float)
    spec = np.fft.rfft(x)
    spec[np.fft.rfftfreq(x.size, dt) > cutoff_hz] = 0.0
    return np.fft.irfft(spec, n=x.size)


@dataclass(frozen=True)
class SimulationResult:
    """Steady-state window of a run (all SI; time series sampled at ``time``).

    ``mesh_force`` columns follow ``mesh_names`` (``"<pair>/<set>"``, sets from 1). ``acceleration`` holds the
    fixed-frame x acceleration of sun, ring and carrier centres (the seed's three sensor places) [m/s^2];
    ``speed_fluctuation`` the angular-velocity perturbation of sun and carrier [rad/s]; ``bearing_force`` the
    magnitude of the sun, carrier and ring support forces [N] (static part included). ``out_of_box`` says how
    much of a lubricated run read its tables outside the predictor's box (None when dry).
    """

    settings: dict
    time: np.ndarray
    mesh_names: tuple
    mesh_force: np.ndarray
    static_mesh_force: np.ndarray
    bearing_force: dict
    acceleration: dict
    speed_fluctuation: dict
    mesh_frequency: float
    time_step: float
    wall_time: float
    timings: dict = field(default_factory=dict)
    #: lubricated runs: per mesh the fractions of the recorded pair-steps whose load lay below / above the table's
    #: w range or was zero (entering), the fraction of positions with R, srr or u_e outside the predictor's box,
    #: box and w range, and the worst mesh (:func:`dynamics.lubrication.load_excursions`); None when dry
    out_of_box: dict | None = None
    #: the tooth pairs re-evaluated at the records (:func:`dynamics.responses.mesh_tribology`): friction power and
    #: thinnest film per record and mesh, base-circle speeds, composite roughness, input power; None: not evaluated
    tribology: dict | None = None
    #: the run's responses, flat keys ``<scope>.<quantity>`` in SI units (:func:`dynamics.responses.system_responses`)
    responses: dict | None = None

    def dynamic_factor(self) -> np.ndarray:
        """max |F_dyn| / F_static per mesh [-]."""
        return np.max(np.abs(self.mesh_force), axis=0) / np.abs(self.static_mesh_force)

    def summary(self) -> dict:
        """Peak-to-peak and RMS of every mesh force, static force, dynamic factor, accelerations, mesh frequency."""
        kv = self.dynamic_factor()
        meshes = {}
        dt = float(self.time[1] - self.time[0]) if self.time.size > 1 else self.time_step
        for i, name in enumerate(self.mesh_names):
            f = self.mesh_force[:, i]
            row = {
                "peak_to_peak_n": float(np.ptp(f)),
                "rms_n": float(np.sqrt(np.mean(f**2))),
                "mean_n": float(np.mean(f)),
                "static_n": float(self.static_mesh_force[i]),
                "dynamic_factor": float(kv[i]),
            }
            if f.size >= 8:
                sp = spectrum(f, dt, self.mesh_frequency, n_harmonics=5)
                row["mesh_harmonic_amplitudes_n"] = sp.harmonic_amplitudes().tolist()
            meshes[name] = row
        return {
            "settings": self.settings,
            "mesh_frequency_hz": self.mesh_frequency,
            "meshes": meshes,
            "acceleration_peak_to_peak_m_s2": {k: float(np.ptp(v)) for k, v in self.acceleration.items()},
            # as the seed's test bench would see them: sampled at 19.2 kHz, i.e. content below 9.6 kHz
            "acceleration_peak_to_peak_below_9600_hz_m_s2": {
                k: float(np.ptp(lowpass(v, dt, BENCH_NYQUIST_HZ))) for k, v in self.acceleration.items()},
            "speed_fluctuation_peak_to_peak_rpm": {
                k: float(np.ptp(v) * 60 / (2 * math.pi)) for k, v in self.speed_fluctuation.items()
            },
            "time_step_s": self.time_step,
            "wall_time_s": self.wall_time,
            "timings_s": self.timings,
            "out_of_box": self.out_of_box,
            # NaN (min_lambda of a dry run) as None: JSON null
            "responses": meta_responses(self),
        }
