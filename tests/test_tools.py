"""Every script in tools/ runs (smoke test with its fast flag) and prints what it promises."""

import json
import subprocess
import sys
from pathlib import Path

TOOLS = Path(__file__).resolve().parent.parent / "tools"


def test_benchmark_quick_prints_every_figure():
    done = subprocess.run([sys.executable, str(TOOLS / "benchmark.py"), "--quick", "--json"],
                          capture_output=True, text=True, check=True, timeout=600)
    figures = json.loads(done.stdout)
    for key in ("closed_form_configs_per_s", "loop_configs_per_s", "closed_form_over_loop",
                "drake_statics_solve_ms", "regions_one_plane_201x201_s", "equilibrium_solve_median_s",
                "simulation_wall_s_per_simulated_s", "quasistatic_closing_ms", "hand_grasp_quasistatic_fixed_s",
                "hand_grasp_quasistatic_free_s", "hand_grasp_simulated_fixed_s", "hand_grasp_simulated_free_s"):
        assert figures[key] > 0, key
    # The batched closed form must beat the loop it is compared with (the aim is 50x; the
    # measured ratio is reported, not asserted, since it depends on the machine).
    assert figures["closed_form_over_loop"] > 1


def test_make_hand_model_check_says_up_to_date():
    done = subprocess.run([sys.executable, str(TOOLS / "make_hand_model.py"), "--check"], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 0 and "up to date" in done.stdout, done.stdout + done.stderr
