"""Shared helpers of the bench/cpca scripts: run a relume tool, describe the machine."""
import json, os, platform, subprocess, time


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return f"{cpu} ({os.cpu_count()} cores)"


def run_tool(argv):
    """Runs a relume tool; returns its wall-clock seconds. Raises on a nonzero exit."""
    t = time.perf_counter()
    p = subprocess.run(argv, capture_output=True, text=True)
    wall = time.perf_counter() - t
    if p.returncode != 0:
        raise RuntimeError(f"{' '.join(argv)} exited {p.returncode}: {p.stderr}")
    return wall


def load_json(path):
    with open(path) as f:
        return json.load(f)
