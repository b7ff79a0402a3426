"""Provenance for every output: package version, config hash, git revision, history line."""

from __future__ import annotations

import datetime as _dt
import functools
import shlex
import subprocess
import sys
from pathlib import Path

from . import __version__


@functools.lru_cache(maxsize=1)
def git_revision() -> str:
    """The git revision of the source tree (with '-dirty' when modified), or 'unknown'."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=here,
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
        return rev + ("-dirty" if dirty else "")
    except (OSError, subprocess.SubprocessError):
        return "unknown"


@functools.lru_cache(maxsize=1)
def machine_description() -> dict:
    """What ran a run or benchmark: CPU model, its nominal clock [MHz], logical CPUs, widest SIMD.

    From /proc/cpuinfo (Linux); fields it lacks are None.  Recorded because the speed of this
    project's virtual machines differs by up to 2.8x between days (README "Cost"): a cost figure is
    comparable only with figures from the same CPU."""
    import os

    info = {"cpu_model": None, "cpu_mhz": None, "logical_cpus": os.cpu_count(), "simd": None}
    try:
        text = Path("/proc/cpuinfo").read_text()
    except OSError:
        return info
    fields = {}
    for line in text.splitlines():
        key, _, value = line.partition(":")
        fields.setdefault(key.strip(), value.strip())
    info["cpu_model"] = fields.get("model name")
    try:
        info["cpu_mhz"] = float(fields["cpu MHz"])
    except (KeyError, ValueError):
        pass
    flags = set(fields.get("flags", "").split())
    info["simd"] = next((f for f in ("avx512f", "avx2", "avx", "sse4_2") if f in flags), None)
    return info


#: the fields of /proc/stat's aggregate "cpu" line, in order (jiffies since boot)
_CPU_FIELDS = ("user", "nice", "system", "idle", "iowait", "irq", "softirq", "steal")


def cpu_times() -> dict | None:
    """The machine's CPU time since boot by kind (/proc/stat, jiffies), or None off Linux."""
    try:
        with open("/proc/stat") as fh:
            first = fh.readline().split()
    except OSError:
        return None
    if not first or first[0] != "cpu":
        return None
    values = [int(v) for v in first[1:1 + len(_CPU_FIELDS)]]
    return dict(zip(_CPU_FIELDS, values + [0] * (len(_CPU_FIELDS) - len(values))))


def cpu_shares(before: dict | None, after: dict | None) -> dict | None:
    """Shares of the machine's CPU time between two ``cpu_times()`` readings: busy (user, nice,
    system, irq, softirq), idle, iowait and steal — the time the hypervisor gave to other guests,
    one cause of a slow hour on a shared virtual machine (not the only one: README "Cost").  None when either is missing or
    no time passed."""
    if not before or not after:
        return None
    delta = {k: after[k] - before[k] for k in _CPU_FIELDS}
    total = sum(delta.values())
    if total <= 0:
        return None
    busy = delta["user"] + delta["nice"] + delta["system"] + delta["irq"] + delta["softirq"]
    return {"busy": busy / total, "idle": delta["idle"] / total, "iowait": delta["iowait"] / total,
            "steal": delta["steal"] / total}


def history_line(command: list[str] | None = None) -> str:
    """A CF ``history`` line: UTC timestamp and the command that made the file."""
    stamp = _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    cmd = " ".join(shlex.quote(a) for a in (command if command is not None else sys.argv))
    return f"{stamp}: {cmd}"


def global_attributes(title: str, config_hash: str, *, particle_spacing_m: float | None = None,
                      previous_history: str | None = None, comment: str = "",
                      command: list[str] | None = None) -> dict[str, str]:
    """CF-1.11 global attributes shared by every netCDF file the pipeline writes.

    Each stage prepends its own timestamped line to ``history`` (CF convention).
    """
    source = f"surfsph {__version__} (weakly compressible SPH, Numba)"
    if particle_spacing_m is not None:
        source += f", particle spacing {particle_spacing_m:g} m"
    history = history_line(command)
    if previous_history:
        history = history + "\n" + previous_history
    attrs = {
        "Conventions": "CF-1.11",
        "title": title,
        "institution": "surfsph developers",
        "source": source,
        "references": ("Jalali Farahani, Dalrymple, Herault & Bilotta, Numerical investigation of "
                       "wave-induced mean flows in the surf zone using the SPH method; Droenen et al. "
                       "(2002), Coastal Engineering 45, 223-238"),
        "history": history,
        "surfsph_version": __version__,
        "config_hash": config_hash,
        "git_revision": git_revision(),
    }
    if comment:
        attrs["comment"] = comment
    if particle_spacing_m is not None:
        attrs["particle_spacing_m"] = f"{particle_spacing_m:g}"
    return attrs
