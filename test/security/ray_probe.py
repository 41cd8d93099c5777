"""A local Ray instance for the Ray attack test: `python ray_probe.py campaign|default`.

campaign: started as the campaign runner starts it (usv_core.campaign.runner.start_ray, no
address); default: a plain `ray.init(include_dashboard=False)`, the control. Runs one task, prints
one JSON line {"gcs": "<address:port>", "pid": <driver pid>} and keeps the instance up until stdin
closes."""
from __future__ import annotations

import json
import os
import sys

if __name__ == "__main__":
    mode = sys.argv[1]
    if mode == "campaign":
        from usv_core.campaign.runner import start_ray
        ctx = start_ray(None, 1)
    else:
        import ray
        ctx = ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    import ray

    @ray.remote
    def one(x):
        return x + 1
    assert ray.get(one.remote(1)) == 2
    print(json.dumps({"gcs": ctx.address_info["gcs_address"], "pid": os.getpid()}), flush=True)
    sys.stdin.read()
    ray.shutdown()
