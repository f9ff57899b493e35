# mappo-curriculum with a team reward for finding each target (reward_discovery) on the preset's
# stage. The paper's reward pays nothing for finding the second target while the first is pursued:
# every UAV's shaping works on its nearest target, and the other scores the same whether anyone
# looks for it or not. A learned-only policy that sees the whole task has to search for it on its
# own; this pays the search. Success is scored as always (both targets rounded up).
description: "mappo, a quarter of the episodes on roundup-4v1, then the preset with a reward for each target found"
kind: trained
algo: mappo
stages:
  - env: roundup-4v1
    share: 0.25
  - start: actor
    env_kwargs: {reward_discovery: 5.0}
