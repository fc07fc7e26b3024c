#!/usr/bin/env bash
# Every benchmark, one after the other (./run.sh bench). Results: bench/results_*.md
set -euo pipefail
export PATH="/usr/bin:/bin:$PATH"
cd "$(dirname "$0")"
/usr/bin/python3 bench_icp.py
/usr/bin/python3 bench_cost.py
/usr/bin/python3 bench_cost.py --crop-radius 30 --out results_cost_all_beams.md
/usr/bin/python3 bench_simulator.py
/usr/bin/python3 bench_calibration.py
/usr/bin/python3 bench_calibration_matrix.py --seeds 2 --jobs 2 --turn-docks 'flat_notch,dock_100deg'
/usr/bin/python3 bench_joint_matrix.py --seeds 2 --max-cycles 30
/usr/bin/python3 bench_robot_errors.py
/usr/bin/python3 bench_holonomic.py --seeds 4
/usr/bin/python3 bench_calibration_need.py
/usr/bin/python3 bench_holonomic.py --robot industrial
/usr/bin/python3 bench_docking.py "$@"
/usr/bin/python3 bench_floor.py
# issue 13: 100 Undock -> Dock cycles against the real nodes in real time (~40 min), the peers in-process
/usr/bin/python3 bench_service.py --ros --cycles 100 --peer-cycles 8
