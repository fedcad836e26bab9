"""The Gymnasium environments: Gymnasium's own checker, seeds, errors, the vectorised form."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hsg  # noqa: F401  (registers the environments)
from hsg.envs import AntMaze, MontezumaRoom

IDS = ["hsg/MontezumaRoom-v0", "hsg/AntMaze-v0"]


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasiums_env_checker_passes(env_id):
    env = gym.make(env_id, render_mode="rgb_array")
    check_env(env.unwrapped, skip_render_check=False)
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3 and frame.any()


def trajectory(env, seed, steps):
    obs, _ = env.reset(seed=seed)
    env.action_space.seed(seed)
    rows = [obs]
    for _ in range(steps):
        obs, reward, terminated, truncated, _ = env.step(env.action_space.sample())
        rows.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return rows


@pytest.mark.parametrize("env_id", IDS)
def test_a_reset_with_the_same_seed_gives_the_same_trajectory(env_id):
    env = gym.make(env_id)
    first, again = trajectory(env, 7, 300), trajectory(env, 7, 300)
    assert len(first) == len(again) and all(np.array_equal(a, b) for a, b in zip(first, again))
    other = trajectory(env, 8, 300)
    # The room starts where it starts; its trajectories part with the actions. The maze's start
    # is drawn from the seed.
    assert any(not np.array_equal(a, b) for a, b in zip(first, other)), "another seed, another trajectory"


def test_max_steps_truncates_the_episode_and_info_says_whether_it_succeeded():
    env = MontezumaRoom(max_steps=50)
    env.reset(seed=0)
    for t in range(50):
        obs, reward, terminated, truncated, info = env.step(0)
        assert isinstance(info["success"], bool) and obs.shape == (len(env.feature_names),)
        if truncated:
            break
    assert truncated and t == 49, "max_steps truncates the episode"


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: MontezumaRoom(max_step=5), "max_step"),
        (lambda: MontezumaRoom(max_steps=0), "max_steps"),
        (lambda: MontezumaRoom(actions="some"), "actions"),
        (lambda: AntMaze(max_steps="far"), "max_steps"),
        (lambda: AntMaze(goal_radius=1.0), "goal_radius"),
        (lambda: MontezumaRoom(render_mode="human"), "render_mode"),
    ],
)
def test_a_bad_argument_raises_a_value_error_naming_it(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_an_action_outside_the_space_raises_a_value_error():
    env = MontezumaRoom()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="18"):
        env.step(18)


@pytest.mark.parametrize("env_id", IDS)
def test_the_vector_form_steps_each_copy_as_the_single_env_does(env_id):
    n, steps, seed = 3, 40, 11
    vec = gym.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", max_steps=25)
    singles = [gym.make(env_id, max_steps=25) for _ in range(n)]
    obs, _ = vec.reset(seed=seed)
    single_obs = [s.reset(seed=seed + i)[0] for i, s in enumerate(singles)]
    assert np.array_equal(obs, np.stack(single_obs))
    vec.action_space.seed(0)
    episodes = [1] * n
    resetting = [False] * n
    for _ in range(steps):
        actions = vec.action_space.sample()
        obs, rewards, terminated, truncated, _ = vec.step(actions)
        for i, s in enumerate(singles):
            if resetting[i]:
                # Next-step autoreset: copy i's k-th episode takes seed + k n + i.
                expected, reward, done = s.reset(seed=seed + episodes[i] * n + i)[0], 0.0, False
                episodes[i] += 1
            else:
                expected, reward, te, tr, _ = s.step(actions[i])
                done = te or tr
                assert (terminated[i], truncated[i]) == (te, tr)
            assert np.array_equal(obs[i], expected) and rewards[i] == reward
            resetting[i] = done
    assert episodes[0] > 1, "the episodes of 25 steps ended and reset within the 40 steps"
