"""Running a built-in law through the Rust CLI (``sim-server run``) under the env's exact conditions.

The section-6 law lives in Rust only (``controllers/src/section6.rs``); the server reports the
k·Z law per step but not this one. So it runs through ``sim-server run``, which steps the very
same ``BatchEnv`` as the server behind ``LineFollow-v1``. Conditions are made identical by
handing the CLI the env's *effective* configuration, as the server's handshake reports it
(``--config``), and the episode's seed (``--seed``): the CLI resets with that seed, so the start
perturbation is drawn from the same RNG stream with the same ``start.lateral_std_m`` and
``start.heading_std_rad``. The episode lasts ``max_steps`` steps (``--duration``) and stops on the
same termination rule. The one difference: the CLI does not clip ω to the env's ``max_omega``
(the metrics report the fraction of commands beyond it, ``omega_saturated``).
"""

from __future__ import annotations

import json
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence

import numpy as np

from .._server import find_server
from .metrics import Trace


@dataclass(frozen=True)
class TrackInfo:
    """What the server says about a track and about the row the built-in laws look at."""

    track: str
    length_m: float
    closed: bool
    horizon_m: float
    kz_gain: float


def _run(args: Sequence[str], out: Path, server_path: Optional[str] = None) -> Dict[str, Any]:
    cmd = [find_server(server_path), "run", *args, "--quiet", "--out", str(out)]
    proc = subprocess.run(cmd, stdin=subprocess.DEVNULL, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"`{' '.join(cmd)}` failed ({proc.returncode}): {proc.stderr.strip()}")
    with open(out / "metrics.json") as f:
        return json.load(f)


def track_info(track: str, horizon_m: float, v0: float, server_path: Optional[str] = None) -> TrackInfo:
    """Length and closedness of ``track``, the effective horizon H of the row nearest ``horizon_m``
    and the default k·Z gain 4·V0/H², all as the Rust side computes them (one 1-step CLI run)."""
    with tempfile.TemporaryDirectory(prefix="lf-track-") as tmp:
        m = _run(["--track", track, "--v0", repr(v0), "--horizon-m", repr(horizon_m), "--duration", "0.04"], Path(tmp), server_path)
    return TrackInfo(track, float(m["track_length_m"]), bool(m["track_closed"]), float(m["horizon_m"]), float(m["k"]))


def _read_trajectory(path: Path, terminated: bool) -> Trace:
    data = np.genfromtxt(path, delimiter=",", names=True)
    data = np.atleast_1d(data)
    # sample i is the state before command i; the last command was never applied
    return Trace(
        t=data["t"], x=data["x"], y=data["y"], lateral_error=data["lateral_error"], progress=data["progress"],
        omega=data["omega"][:-1], v=data["v"][:-1], terminated=terminated,
    )


def run_law(
    controller: str,
    config: Mapping[str, Any],
    track: str,
    seeds: Sequence[int],
    max_steps: int,
    law_args: Sequence[str] = (),
    server_path: Optional[str] = None,
) -> List[Trace]:
    """One episode per seed of ``sim-server run --controller CONTROLLER`` with the env config ``config``.

    ``law_args`` are extra flags of the law (e.g. ``["--horizon-m", "0.25"]``). The CLI's default
    threshold, halfway between line and ground, is the server reference's too.
    """
    traces: List[Trace] = []
    args = ["--controller", controller, "--track", track, "--v0", repr(float(config["v0"]))]
    args += ["--duration", repr(max_steps * float(config["dt"]))]
    args += list(law_args)
    with tempfile.TemporaryDirectory(prefix="lf-cli-") as tmp:
        cfg_path = Path(tmp) / "config.json"
        cfg_path.write_text(json.dumps(dict(config)))
        for seed in seeds:
            out = Path(tmp) / f"seed{seed}"
            m = _run([*args, "--config", str(cfg_path), "--seed", str(int(seed))], out, server_path)
            steps = int(round(float(m["duration_s"]) / float(m["dt"])))
            if steps != max_steps:
                raise RuntimeError(f"the CLI ran {steps} steps, {max_steps} were asked for")
            traces.append(_read_trajectory(out / "trajectory.csv", m["ending"] == "terminated"))
    return traces
