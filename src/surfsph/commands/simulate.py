"""``surfsph simulate``: run the SPH scene of a case at one resolution, sampling the probes.

Restartable: started again after a kill it resumes from ``run/checkpoint.npz`` (no lost and no
duplicated probe samples).  Writes ``run/complete.json`` last; that is the Snakemake output.
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path

from ._common import add_config_args, resolve


def register(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="run the SPH simulation of a case at one particle spacing",
                              description="Build the case's SPH scene (fluid, bed, walls, piston, probe "
                                          "nodes), run it to run.duration_s, stream probe samples to "
                                          "RUN_DIR/probes/ and checkpoint; resume if a checkpoint exists.")
    add_config_args(p, dx=True)
    p.add_argument("--run-dir", required=True, metavar="DIR", help="run directory (results/<case>/dx<dx>/run)")
    p.add_argument("--threads", type=int, default=None, metavar="N",
                   help="Numba threads (default: NUMBA_NUM_THREADS or all cores)")
    p.add_argument("--duration", type=float, default=None, metavar="SECONDS",
                   help="simulated time to reach, s (default: the case's run.duration_s)")
    p.add_argument("--stop-after-wall", type=float, default=None, metavar="SECONDS",
                   help="checkpoint and stop after this much wall time (batch-queue limits); rerun to continue")
    p.set_defaults(func=run)


def _setup_logging(run_dir: Path) -> None:
    root = logging.getLogger("surfsph")
    if not root.handlers:
        handler = logging.StreamHandler(sys.stderr)
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(message)s", "%H:%M:%S"))
        root.addHandler(handler)
    root.setLevel(logging.INFO)


def run(args) -> int:
    from ..errors import ConfigError
    config, case_cfg, dx = resolve(args)
    if args.threads is not None and args.threads < 1:
        raise ConfigError(f"--threads must be at least 1, got {args.threads}")
    run_dir = Path(args.run_dir)
    _setup_logging(run_dir)
    import numba

    if args.threads:
        # set_num_threads only (at most the NUMBA_NUM_THREADS the process started with, which the
        # rule exports): changing os.environ here would make numba refuse to run in this process
        numba.set_num_threads(min(args.threads, numba.config.NUMBA_NUM_THREADS))
    from ..simulation_run import run_case

    duration = args.duration if args.duration is not None else case_cfg["run"]["duration_s"]
    if duration <= 0:
        raise ConfigError(f"--duration must be positive, got {duration}")
    t0 = time.time()
    summary = run_case(case_cfg, dx, run_dir, duration_s=duration, stop_after_wall_s=args.stop_after_wall)
    logging.getLogger("surfsph").info("simulate %s dx %g: %s in %.1f s wall", case_cfg["name"], dx,
                                      "complete" if summary["complete"] else "stopped early",
                                      time.time() - t0)
    print(json.dumps(summary, indent=2))
    if summary.get("stopped_by") not in (None, "requested"):
        # stopped by a signal (batch time limit, Ctrl-C): the checkpoint is written; rerun to continue
        print(f"surfsph simulate: stopped by {summary['stopped_by']} at t = {summary['time_s']:.4f} s after "
              f"checkpointing; run the same command again to continue", file=sys.stderr)
        return 1
    return 0
