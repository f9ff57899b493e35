"""The joint replay buffer samples whole arenas: every agent of one (time, arena) together."""

import numpy as np
import pytest
from gymnasium import spaces

from sb3_roundup.algorithms.joint_buffer import JointReplayBuffer

N_ARENAS, N_AGENTS, OBS = 4, 3, 5


def encoded(t, n_slots):
    """Observation of slot s at time t: [t, arena, agent, 0, 0]."""
    slots = np.arange(n_slots)
    obs = np.zeros((n_slots, OBS), np.float32)
    obs[:, 0], obs[:, 1], obs[:, 2] = t, slots // N_AGENTS, slots % N_AGENTS
    return obs


def filled_buffer(steps=50, timeout_every=7, rows=1000, **kwargs):
    n_slots = N_ARENAS * N_AGENTS
    buffer = JointReplayBuffer(
        rows * n_slots,
        spaces.Box(-1e6, 1e6, (OBS,)),
        spaces.Box(-1, 1, (1,)),
        device="cpu",
        n_envs=n_slots,
        n_agents=N_AGENTS,
        **kwargs,
    )
    for t in range(steps):
        obs, next_obs = encoded(t, n_slots), encoded(t + 1, n_slots)
        actions = (obs[:, 1:2] * 10 + obs[:, 2:3]) / 100.0  # arena * 10 + agent, scaled into [-1, 1]
        rewards = t * 100.0 + obs[:, 1] * 10 + obs[:, 2]
        done = t % timeout_every == timeout_every - 1
        dones = np.full(n_slots, done)
        # Odd arenas end by the time limit (bootstrap), even arenas by success (terminal).
        infos = [{"TimeLimit.truncated": bool(done and (s // N_AGENTS) % 2)} for s in range(n_slots)]
        buffer.add(obs, next_obs, actions, rewards, dones, infos)
    return buffer


def test_samples_are_whole_arenas_in_agent_order():
    np.random.seed(0)
    batch = filled_buffer().sample(256)
    obs = batch.observations.numpy()
    assert obs.shape == (256, N_AGENTS, OBS) and batch.actions.shape == (256, N_AGENTS, 1)
    assert batch.rewards.shape == batch.dones.shape == (256, N_AGENTS, 1)
    # One time and one arena per sample, agents 0..N-1 in order.
    assert (obs[:, :, 0] == obs[:, :1, 0]).all() and (obs[:, :, 1] == obs[:, :1, 1]).all()
    assert (obs[:, :, 2] == np.arange(N_AGENTS)).all()
    # Actions, rewards and next observations belong to the same (time, arena, agent).
    np.testing.assert_allclose(batch.actions.numpy()[..., 0], (obs[:, :, 1] * 10 + obs[:, :, 2]) / 100.0, rtol=1e-6)
    np.testing.assert_allclose(batch.rewards.numpy()[..., 0], obs[:, :, 0] * 100 + obs[:, :, 1] * 10 + obs[:, :, 2])
    np.testing.assert_array_equal(batch.next_observations.numpy()[:, :, 0], obs[:, :, 0] + 1)
    assert len(np.unique(obs[:, 0, 1])) == N_ARENAS and len(np.unique(obs[:, 0, 0])) > 10


def test_timeouts_are_not_dones():
    np.random.seed(1)
    batch = filled_buffer().sample(2000)
    obs, dones = batch.observations.numpy(), batch.dones.numpy()[..., 0]
    ended = obs[:, 0, 0] % 7 == 6
    odd = obs[:, 0, 1] % 2 == 1
    assert (dones[ended & ~odd] == 1).all()  # success: terminal
    assert (dones[ended & odd] == 0).all()  # time limit: bootstrapped
    assert (dones[~ended] == 0).all()
    assert (ended & odd).any() and (ended & ~odd).any()


def reward(t, arena, agent):
    return t * 100.0 + arena * 10 + agent


def test_n_step_returns_stop_at_the_episode_end_and_bootstrap_from_the_last_step():
    np.random.seed(2)
    gamma, n = 0.5, 3
    batch = filled_buffer(n_steps=n, gamma=gamma).sample(3000)
    obs = batch.observations.numpy()
    t, arena, agent = obs[..., 0], obs[..., 1], obs[..., 2]
    # Episodes end at t = 6, 13, 20, ... (t % 7 == 6); the newest row is t = 49.
    steps = np.minimum.reduce([np.full_like(t, n), 6 - t % 7 + 1, 49 - t + 1])
    expected = sum(np.where(k < steps, gamma**k * reward(t + k, arena, agent), 0.0) for k in range(n))
    np.testing.assert_allclose(batch.rewards.numpy()[..., 0], expected, rtol=1e-6)
    np.testing.assert_allclose(batch.discounts.numpy()[..., 0], gamma**steps, rtol=1e-6)
    np.testing.assert_array_equal(batch.next_observations.numpy()[..., 0], t + steps)  # the last step's next observation
    ends_here = (t + steps - 1) % 7 == 6
    terminal = ends_here & (arena % 2 == 0)  # even arenas end by success, odd ones by the time limit
    np.testing.assert_array_equal(batch.dones.numpy()[..., 0], terminal)
    for case in (steps == 3, steps == 2, steps == 1, terminal, ends_here & ~terminal, t == 49):
        assert case.any()  # every case above was drawn
    # One step (the default) is the plain transition, without discounts.
    one = filled_buffer().sample(8)
    assert one.discounts is None and (one.next_observations[..., 0] == one.observations[..., 0] + 1).all()


def test_n_step_returns_wrap_around_a_full_buffer_but_never_into_older_data():
    buffer = filled_buffer(steps=13, timeout_every=1000, rows=10, n_steps=3, gamma=0.5)  # rows 0-2 hold t = 10-12
    assert buffer.full and buffer.pos == 3
    np.random.seed(0)
    batch = buffer._get_samples(np.array([9, 1, 2]))  # t = 9, 11, 12
    t = batch.observations.numpy()[:, 0, 0]
    np.testing.assert_array_equal(t, [9, 11, 12])
    np.testing.assert_array_equal(batch.next_observations.numpy()[:, 0, 0], [12, 13, 13])  # from row 9 into row 0 and 1
    arena = batch.observations.numpy()[:, 0, 1]
    expected = [
        reward(9, arena[0], 0) + 0.5 * reward(10, arena[0], 0) + 0.25 * reward(11, arena[0], 0),
        reward(11, arena[1], 0) + 0.5 * reward(12, arena[1], 0),  # row 3 after the newest row holds t = 3
        reward(12, arena[2], 0),
    ]
    np.testing.assert_allclose(batch.rewards.numpy()[:, 0, 0], expected, rtol=1e-6)
    np.testing.assert_allclose(batch.discounts.numpy()[:, 0, 0], [0.125, 0.25, 0.5])


def test_bad_arguments():
    box = spaces.Box(-1, 1, (OBS,))
    with pytest.raises(ValueError, match="cannot be grouped"):
        JointReplayBuffer(100, box, spaces.Box(-1, 1, (1,)), n_envs=7, n_agents=3)
    with pytest.raises(ValueError, match="optimize_memory_usage"):
        JointReplayBuffer(100, box, spaces.Box(-1, 1, (1,)), n_envs=6, n_agents=3, optimize_memory_usage=True)
    with pytest.raises(ValueError, match=r"n_steps=0 is invalid: must be an integer >= 1"):
        JointReplayBuffer(100, box, spaces.Box(-1, 1, (1,)), n_envs=6, n_agents=3, n_steps=0)
    empty = JointReplayBuffer(100, box, spaces.Box(-1, 1, (1,)), n_envs=6, n_agents=3)
    with pytest.raises(RuntimeError, match="empty"):
        empty.sample(4)


def test_a_pickled_buffer_holds_only_its_written_rows_and_loads_whole():
    import pickle

    from sb3_roundup.algorithms.joint_buffer import _STORAGE

    buffer = filled_buffer(steps=50)
    data = pickle.dumps(buffer)
    assert len(data) < 0.1 * sum(getattr(buffer, name).nbytes for name in _STORAGE)  # 50 of 1000 rows
    loaded = pickle.loads(data)
    assert (loaded.pos, loaded.full, loaded.buffer_size) == (buffer.pos, buffer.full, buffer.buffer_size)
    for name in _STORAGE:
        assert np.array_equal(getattr(loaded, name), getattr(buffer, name)), name
        assert getattr(loaded, name).dtype == getattr(buffer, name).dtype, name
    assert not hasattr(loaded, "_written_rows")
    n_slots = N_ARENAS * N_AGENTS
    zeros = np.zeros(n_slots)
    loaded.add(encoded(50, n_slots), encoded(51, n_slots), zeros[:, None], zeros, zeros, [{}] * n_slots)
    assert loaded.pos == 51 and loaded.observations[50, 0, 0] == 50  # it goes on filling where it was

    # A buffer pickled whole (before trimming existed, or full) loads as it was.
    old = pickle.loads(pickle.dumps(buffer.__dict__))
    legacy = JointReplayBuffer.__new__(JointReplayBuffer)
    legacy.__setstate__(old)
    assert all(np.array_equal(getattr(legacy, n), getattr(buffer, n)) for n in _STORAGE)
    wrapped = filled_buffer(steps=1001)
    assert wrapped.full and len(pickle.dumps(wrapped)) > sum(getattr(wrapped, n).nbytes for n in _STORAGE)
