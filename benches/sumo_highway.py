"""SUMO beside mdgsim in one run: IDM traffic on a straight three-lane highway.

    .venv/bin/pip install '.[bench]'          # libsumo (an optional benchmark dependency)
    .venv/bin/python benches/sumo_highway.py [--quick] [--no-cargo]

The SUMO side: libsumo (SUMO's C++ core in-process, no TraCI socket), the
IDM car-following model with SUMO's default LC2013 lane changing, 0.1 s
steps, on ``copies`` parallel 1.2 km three-lane roads (one per 64 vehicles,
as mdgsim's criterion scenes put two highways side by side for 128 and
more). Vehicles are inserted spread along the first 900 m at 15 m/s
(SUMO inserts a vehicle only where it could brake to a stop at IDM's
comfortable 2 m/s^2), so every one stays on the road for the 91 steps of
an episode; only ``simulationStep`` is timed. SUMO checks no boxes and no road edges.

The mdgsim side: the criterion benches of ``crates/env/benches/sim.rs``
(``all_vehicles_idm``: every vehicle on lane-aware IDM with collision,
off-road and every metric, one core; ``batched_idm``: 16 scenes on 1 and 2
threads), run here with ``cargo bench`` unless ``--no-cargo``, which reads
the last results under ``target/criterion``. The table gives agent-steps/s
and the ratio to SUMO's one-core figure at the nearest vehicle count.

:func:`sumo_agent_steps_per_s` is also used by ``benches/python_env.py``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
LENGTH = 1200.0
LANE_WIDTH = 3.7
#: Our IDM's defaults (crates/env/src/idm/model.rs), given to SUMO's IDM.
IDM = dict(accel=1.0, decel=2.0, tau=1.5, minGap=1.0, delta=4.0, emergencyDecel=8.0)


def _net_xml(copies: int) -> str:
    """A SUMO network of ``copies`` parallel straight three-lane edges, 150 m apart."""
    edges, junctions = [], []
    for c in range(copies):
        y = 150.0 * c
        lanes = "\n".join(
            f'    <lane id="e{c}_{k}" index="{k}" speed="29.00" length="{LENGTH:.2f}" width="{LANE_WIDTH}" '
            f'shape="0.00,{y + k * LANE_WIDTH:.2f} {LENGTH:.2f},{y + k * LANE_WIDTH:.2f}"/>'
            for k in range(3)
        )
        edges.append(f'  <edge id="e{c}" from="a{c}" to="b{c}" priority="1">\n{lanes}\n  </edge>')
        top = y + 3 * LANE_WIDTH
        inc = " ".join(f"e{c}_{k}" for k in range(3))
        junctions.append(
            f'  <junction id="a{c}" type="dead_end" x="0.00" y="{y:.2f}" incLanes="" intLanes="" '
            f'shape="0.00,{top:.2f} 0.00,{y - LANE_WIDTH:.2f}"/>\n'
            f'  <junction id="b{c}" type="dead_end" x="{LENGTH:.2f}" y="{y:.2f}" incLanes="{inc}" intLanes="" '
            f'shape="{LENGTH:.2f},{y - LANE_WIDTH:.2f} {LENGTH:.2f},{top:.2f}"/>'
        )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n<net version="1.20" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">\n'
        f'  <location netOffset="0.00,0.00" convBoundary="0.00,0.00,{LENGTH:.2f},{150.0 * copies:.2f}" '
        'origBoundary="0.00,0.00,1.00,1.00" projParameter="!"/>\n' + "\n".join(edges) + "\n" + "\n".join(junctions) + "\n</net>\n"
    )


def _routes_xml(copies: int, vehicles: int) -> str:
    idm = " ".join(f'{k}="{v}"' for k, v in IDM.items())
    lines = [f'  <vType id="idm" carFollowModel="IDM" {idm} length="4.8" width="2.0" maxSpeed="29.0"/>']
    lines += [f'  <route id="r{c}" edges="e{c}"/>' for c in range(copies)]
    per = vehicles // copies
    for c in range(copies):
        for i in range(per):
            lane, slot = i % 3, i // 3
            pos = 20.0 + slot * (880.0 / max(1, (per + 2) // 3))
            lines.append(
                f'  <vehicle id="v{c}_{i}" type="idm" route="r{c}" depart="0" departLane="{lane}" '
                f'departPos="{pos:.2f}" departSpeed="15.0"/>'
            )
    return "<routes>\n" + "\n".join(lines) + "\n</routes>\n"


def sumo_agent_steps_per_s(vehicles: int, seconds: float = 3.0, steps: int = 91) -> float:
    """SUMO's agent-steps/s (one core) for ``vehicles`` IDM vehicles, 64 per road copy.

    Raises ImportError when libsumo is not installed.
    """
    import libsumo

    copies = max(1, round(vehicles / 64))
    with tempfile.TemporaryDirectory() as d:
        net, rou = Path(d) / "h.net.xml", Path(d) / "h.rou.xml"
        net.write_text(_net_xml(copies))
        rou.write_text(_routes_xml(copies, vehicles))
        args = ["-n", str(net), "-r", str(rou), "--step-length", "0.1", "--no-step-log", "true",
                "--no-warnings", "true", "--collision.action", "none", "--seed", "0"]
        libsumo.start(["sumo", *args])
        try:
            n, elapsed = 0, 0.0
            while elapsed < seconds:
                libsumo.load(args)
                libsumo.simulationStep()  # insertion step, not timed
                if libsumo.vehicle.getIDCount() != vehicles:
                    raise RuntimeError(
                        f"SUMO inserted {libsumo.vehicle.getIDCount()} of {vehicles} vehicles"
                    )
                for _ in range(steps):
                    t0 = time.perf_counter()
                    libsumo.simulationStep()
                    elapsed += time.perf_counter() - t0
                    n += libsumo.vehicle.getIDCount()
        finally:
            libsumo.close()
    return n / elapsed


def _criterion(group: str, name: str) -> float | None:
    """Agent-steps/s of one criterion bench from its last run, or None."""
    d = ROOT / "target" / "criterion" / group / name / "new"
    try:
        est = json.loads((d / "estimates.json").read_text())
        bench = json.loads((d / "benchmark.json").read_text())
    except (OSError, ValueError):
        return None
    elements = (bench.get("throughput") or {}).get("Elements")
    if not elements:
        return None
    # Criterion's headline figure: the slope of its linear sampling, else the mean.
    time_ns = (est.get("slope") or est["mean"])["point_estimate"]
    return elements / (time_ns * 1e-9)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="1 s per SUMO figure instead of 5")
    p.add_argument("--no-cargo", action="store_true", help="read the last criterion results instead of running them")
    args = p.parse_args()
    seconds = 1.0 if args.quick else 5.0
    try:
        sumo = {n: sumo_agent_steps_per_s(n, seconds) for n in (64, 128)}
    except ImportError:
        sys.exit("libsumo is not installed: .venv/bin/pip install '.[bench]'")
    sumo_before = dict(sumo)
    if not args.no_cargo:
        env = dict(os.environ)
        subprocess.run(
            ["cargo", "bench", "-p", "mdgsim-env", "--bench", "sim", "--", "all_vehicles_idm|batched_idm"],
            cwd=ROOT, check=True, env=env,
        )
        # SUMO again after cargo, so that a machine whose speed drifts shows it.
        sumo = {n: 0.5 * (sumo[n] + sumo_agent_steps_per_s(n, seconds)) for n in sumo}
    rows = [
        ("all_vehicles_idm", "highway_71tracks", "IDM + all metrics, 1 core, 71 tracks", 64),
        ("all_vehicles_idm", "two_highways_142tracks", "IDM + all metrics, 1 core, 142 tracks", 128),
        ("all_vehicles_idm", "womd_fixture", "IDM + all metrics, 1 core, WOMD fixture (83 tracks)", 64),
        ("batched_idm", "16_scenes_1_threads", "batched stepper, 16 scenes, 1 thread", 64),
        ("batched_idm", "16_scenes_2_threads", "batched stepper, 16 scenes, 2 threads", 64),
    ]
    print(f"SUMO (libsumo, IDM + LC2013, 1 core): 64 vehicles {sumo[64]:,.0f}, 128 vehicles {sumo[128]:,.0f} "
          f"agent-steps/s (before cargo: {sumo_before[64]:,.0f} / {sumo_before[128]:,.0f})")
    print(f"{'mdgsim':58s} {'agent-steps/s':>14s} {'x SUMO':>7s}")
    for group, name, what, n in rows:
        v = _criterion(group, name)
        if v is None:
            print(f"{what:58s} {'(not run)':>14s}")
            continue
        print(f"{what:58s} {v:14,.0f} {v / sumo[n]:7.2f}  (SUMO at {n})")


if __name__ == "__main__":
    main()
