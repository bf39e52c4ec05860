#!/usr/bin/python3
"""PyTorch (CPU, one thread) on the same model file: the network alone at L = 5, 15, 30, 45,
median over many runs. Prints one JSON object (see bench/engine-speed).

    bench/engine_speed_torch.py M.safetensors [runs]
"""
import json
import os
import resource
import sys
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "models", "train"))
import torch  # noqa: E402
from export import load_model  # noqa: E402

path, runs = sys.argv[1], int(sys.argv[2]) if len(sys.argv) > 2 else 200
torch.set_num_threads(1)
model, _ = load_model(path)
out = {"engine": f"PyTorch {torch.__version__} (cpu)", "threads": 1, "network_ms": {}}
with torch.inference_mode():
    for L in (5, 15, 30, 45):
        x = torch.sin(torch.arange((10 + L + 1) * model.cfg.d_in, dtype=torch.float32)).view(1, -1, model.cfg.d_in)
        for _ in range(max(5, runs // 10)):
            model(x)
        ms = []
        for _ in range(runs):
            start = time.perf_counter()
            model(x)
            ms.append((time.perf_counter() - start) * 1e3)
        out["network_ms"][str(L)] = sorted(ms)[runs // 2]
out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
