"""Parameter counts of GCMSA's and MADDPG's actors and critics on every preset, as a markdown table.

    python benchmarks/model_sizes.py

The critics of a fair comparison are of comparable size (docs/algorithms.md quotes this table).
"""

from __future__ import annotations

from sb3_roundup import GCMSA, MADDPG, make_vec_env
from sb3_roundup.env.config import SCENARIOS

#: MADDPG's critic for the two-target presets, where the default [192, 192] grows past 1.5x GCMSA's.
SMALL_MADDPG = dict(net_arch=dict(pi=[192, 192], qf=[128, 128]))


def count(module) -> int:
    return sum(p.numel() for p in module.parameters())


def main() -> None:
    print("| scenario | GCMSA critic | GCMSA actor | MADDPG critic (ratio) | MADDPG actor | MADDPG critic at qf=[128, 128] |")
    print("|---|---:|---:|---:|---:|---:|")
    for scenario in SCENARIOS:
        env = make_vec_env(scenario, n_envs=1, seed=0)
        gcmsa, maddpg = GCMSA("MlpPolicy", env), MADDPG("MlpPolicy", env)
        small = MADDPG("MlpPolicy", env, policy_kwargs=SMALL_MADDPG)
        critic, default, smaller = count(gcmsa.critic), count(maddpg.critic), count(small.critic)
        print(
            f"| {scenario} | {critic:,} | {count(gcmsa.actor):,} | {default:,} ({default / critic:.2f}x) "
            f"| {count(maddpg.actor):,} | {smaller:,} ({smaller / critic:.2f}x) |"
        )


if __name__ == "__main__":
    main()
