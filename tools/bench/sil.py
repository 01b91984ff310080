"""SIL loop benchmark: simulated days per wall second over zenoh and in-process."""
from __future__ import annotations

NAME = "sil"
HELP = "SIL loop on the short scenario: sim days per wall second over zenoh and in-process, grants, ratio"
DAYS = 3.0


def run(args) -> dict:
    from tools.bench import in_process_run
    from tools.runtime.orchestrator import run_processes
    from tools.cli.runargs import free_port

    with in_process_run(DAYS, "i") as (sc, tmp, inproc):
        z = run_processes("ep_gemini", sc, tmp / "z", free_port(), DAYS, None, ["epg", "bench", "sil"],
                          show_progress=False)
    msgs = sum(inproc["published"].values())
    return {
        "scenario": f"ep_gemini, first {DAYS:g} days",
        "grants": inproc["steps"],
        "messages": msgs,
        "in_process_wall_s": round(inproc["wall_s"], 2),
        "zenoh_wall_s (4 processes, incl. start-up)": round(z["wall_s"], 2),
        "in_process_sim_days_per_wall_s": round(DAYS / inproc["wall_s"], 2),
        "zenoh_sim_days_per_wall_s": round(DAYS / z["wall_s"], 2),
        "zenoh_loop_wall_s (first grant to last)": round(z["loop_wall_s"], 2),
        "zenoh / in-process wall ratio (incl. start-up)": round(z["wall_s"] / inproc["wall_s"], 2),
        "zenoh / in-process ratio, SIL loop only": round(z["loop_wall_s"] / inproc["wall_s"], 2),
    }
