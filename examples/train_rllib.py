"""Ray RLlib PPO (new API stack) on the native vector env: one sim server per env runner.

Needs ``pip install "ray[rllib]" torch ./python-client`` (Ray pins gymnasium 1.2.2; linefollow
supports it).

    python examples/train_rllib.py --env-runners 2 --envs-per-runner 8 --iterations 2
    python examples/train_rllib.py --cluster --iterations 2  # a 2-node Ray cluster on this host
    python examples/train_rllib.py --throughput  # sampling env-steps/s with 1 and 2 env runners

On real machines: install the wheel (with ray[rllib] and torch) on every node, start
``ray start --head`` on one and ``ray start --address=HEAD:6379`` on the others, then run this
script on the head with ``--address auto``. Shared memory is node-local: each env runner starts
its own server on its own node, so nothing but Ray's own traffic crosses the network.
"""

from __future__ import annotations

import argparse
import json
import time


def _num(x):
    return None if x is None else round(float(x), 3)


def sampling_throughput(algo, steps_per_runner: int) -> float:
    """Env-steps per second sampled by all remote env runners at once (no training)."""
    algo.env_runner_group.foreach_env_runner(
        lambda r: r.sample(num_timesteps=256), local_env_runner=False
    )  # warm up
    t0 = time.perf_counter()
    counts = algo.env_runner_group.foreach_env_runner(
        lambda r: sum(len(e) for e in r.sample(num_timesteps=steps_per_runner)),
        local_env_runner=False,
    )
    return sum(counts) / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument("--env-runners", type=int, default=2)
    p.add_argument("--envs-per-runner", type=int, default=8)
    p.add_argument("--iterations", type=int, default=2)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--cluster",
        action="store_true",
        help="simulate a 2-node cluster (head + 1 node, 1 CPU each) on this host",
    )
    p.add_argument("--address", default=None, help="join a running Ray cluster (e.g. auto)")
    p.add_argument(
        "--throughput",
        action="store_true",
        help="measure sampling with 1 and 2 env runners instead of training",
    )
    p.add_argument(
        "--throughput-steps", type=int, default=4096, help="env-steps per runner for --throughput"
    )
    a = p.parse_args()

    import ray
    from linefollow.adapters.rllib import ppo_config, runner_nodes

    cluster = None
    if a.cluster:
        from ray.cluster_utils import Cluster

        # each node has its own CPU: one env runner fits on each, so they land on both nodes
        cluster = Cluster(initialize_head=True, head_node_args={"num_cpus": 1})
        cluster.add_node(num_cpus=1)
        ray.init(address=cluster.address)
        cluster.wait_for_nodes()
        a.env_runners = 2
    else:
        ray.init(address=a.address, num_cpus=None if a.address else max(2, a.env_runners))
    try:
        if a.throughput:
            out = {}
            for k in (1, 2):
                algo = ppo_config(
                    num_env_runners=k, num_envs_per_env_runner=a.envs_per_runner, seed=a.seed
                ).build_algo()
                out[f"{k}_env_runners"] = round(sampling_throughput(algo, a.throughput_steps), 1)
                algo.stop()
            print(
                json.dumps({"sampling_env_steps_per_s": out, "envs_per_runner": a.envs_per_runner})
            )
            return
        algo = ppo_config(
            num_env_runners=a.env_runners, num_envs_per_env_runner=a.envs_per_runner, seed=a.seed
        ).build_algo()
        nodes = runner_nodes(algo)
        print(json.dumps({"env_runner_nodes": nodes, "distinct_nodes": len(set(nodes.values()))}))
        for it in range(a.iterations):
            t0 = time.perf_counter()
            res = algo.train()
            er = res.get("env_runners", {})
            steps = int(er.get("num_env_steps_sampled", 0) or 0)
            print(
                json.dumps(
                    {
                        "iteration": it + 1,
                        "env_steps": steps,
                        "wall_s": round(time.perf_counter() - t0, 1),
                        "episode_return_mean": _num(er.get("episode_return_mean")),
                    }
                )
            )
            if not steps:
                raise SystemExit(
                    "RLlib sampled 0 env steps: an env runner failed (see the log above)"
                )
        algo.stop()
    finally:
        ray.shutdown()
        if cluster is not None:
            cluster.shutdown()


if __name__ == "__main__":
    main()
