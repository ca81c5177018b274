"""Plant-physics benchmarks in one go: work–precision, MuJoCo side by side, stress.

    .venv/bin/python benchmarks/physics_bench.py OUT_DIR [--stress-horizon S] [--quick]

Writes OUT_DIR/physics_bench.json (and the work–precision PNG); the same figures as
``bolas sim bench --json``, ``bolas bench peers --json`` and ``bolas sim stress --json``.
Figures and the commands that made them are recorded in benchmarks/physics.md.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("out", type=Path)
    parser.add_argument("--stress-horizon", type=float, default=60.0)
    parser.add_argument("--quick", action="store_true")
    args = parser.parse_args()
    from sim.peers.compare import compare
    from sim.physics.bench import work_precision
    from sim.physics.stress import stress
    from sim.viz.plots import work_precision as plot

    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.time()
    result = {
        "work_precision": work_precision(quick=args.quick),
        "peers": compare(steps=2000 if args.quick else 20000),
        "stress": stress(horizon_s=args.stress_horizon),
        "total_wall_s": None,
    }
    result["total_wall_s"] = time.time() - t0
    wp = result["work_precision"]
    wp["plot"] = str(plot(wp["rows"], args.out, "work–precision (error vs wall time)"))

    def plain(v):
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        return v.tolist() if hasattr(v, "tolist") else v

    (args.out / "physics_bench.json").write_text(json.dumps(plain(result), indent=2))
    print(json.dumps({"out": str(args.out), "total_wall_s": result["total_wall_s"]}))


if __name__ == "__main__":
    main()
