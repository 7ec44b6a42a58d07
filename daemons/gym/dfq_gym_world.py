#!/usr/bin/env python3
"""dfq-gym-world: a DFQ world server for any Gymnasium environment with discrete actions and
render_mode="rgb_array", speaking the DFQ protocol through LCM's Python bindings.

It announces its task (dfq.task2_t on DFQ_TASK: actions, image size, step cap, evaluation
starts drawn by re-seeding, what counts as a success: --success, by default the
environment's own, SUCCESS_RULES) when it starts and with each heartbeat; it answers
episode_control_t on DFQ_EPISODE_CONTROL with the episode's first observation_t on
DFQ_OBSERVATION and action_t on DFQ_ACTION with the next one. The images are the rendered
frames, cropped (--crop), turned grey (ITU-R BT.601 luma), averaged down to --width x
--height, with N(0, sigma^2) noise (--noise, on intensities in [0, 1], clipped) and 8-bit
quantisation, as the maze's sensor does. The true state (the environment's first two state
numbers, e.g. MountainCar's position and velocity) rides along for scores and pictures only.

With --explore-starts a training start (START_RANDOM without reseed) puts the environment
in a state drawn uniformly from its observation box (from --seed and the episode's number,
which the world counts on from --first-episode where the agent gives none, and with
--first-episode N > 1 from N too: tools/dfq-run gives each resumed session's training world
a new N above the last, so no start repeats), the
exploring starts of batch RL: MountainCar's own reset leaves the car in the valley at rest,
where random actions never reach the flag. Evaluation starts (reseeded) stay the
environment's own reset(seed=EVAL_SEED + i). An environment whose box is unbounded, or whose
state is not a vector of the box's shape (env.unwrapped.state), is refused (exit 2).
--check-options makes the environment and checks all this, and starts nothing.

Every message from the bus is untrusted: one that does not decode, names an action the task
does not have or answers another episode or step is counted and dropped (status_t on
DFQ_STATUS says how many). SIGINT and SIGTERM end it cleanly. Exit status 0, 1 on failure,
2 on a usage error. Needs the modules lcm, gymnasium (and pygame for the classic-control
environments' rendering), numpy and the generated package dfq (PYTHONPATH=build/lcmtypes/python);
tools/install-deps puts them in .venv/.

    dfq-gym-world --env MountainCar-v0 --width 40 --height 30 --lcm-url 'udpm://...?ttl=0'
"""
import argparse
import os
import signal
import struct
import sys
import time

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")  # headless rendering
os.environ.setdefault("SDL_AUDIODRIVER", "dummy")
# one BLAS thread: the sensor's small matrix products take 3 ms a frame so, but 270 ms when
# OpenBLAS's threads contend for a loaded machine's cores (set before numpy is imported)
for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

PROGRAM = "dfq-gym-world"


def project_version():
    """The project's version: share/dfq/version when installed, CMakeLists.txt in the tree."""
    here = os.path.dirname(os.path.abspath(__file__))
    installed = os.path.join(here, "..", "share", "dfq", "version")
    try:
        with open(installed) as f:
            return f.read().strip()
    except OSError:
        pass
    try:
        with open(os.path.join(here, "..", "..", "CMakeLists.txt")) as f:
            for line in f:
                if line.startswith("project(dfq VERSION "):
                    return line.split()[2]
    except OSError:
        pass
    return "unknown"

# Action names of environments whose actions have them (others: "0", "1", ...).
ACTION_NAMES = {
    "MountainCar-v0": ["push left", "no push", "push right"],
    "CartPole-v1": ["push left", "push right"],
    "Acrobot-v1": ["torque -1", "torque 0", "torque +1"],
}
STATE_NAMES = {
    "MountainCar-v0": ["position", "velocity"],
    "CartPole-v1": ["cart position", "cart velocity"],
}
# What counts as a success of an evaluation episode (task2_t.success) where it is not the
# terminal state (Gymnasium's `terminated`: MountainCar's flag, Acrobot's height): CartPole
# succeeds by standing until the step cap, and terminates when it falls.
SUCCESS_RULES = {
    "CartPole-v0": "timeout",
    "CartPole-v1": "timeout",
}


def parse_crop(text):
    try:
        x, y, w, h = (int(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError("expected X,Y,W,H (pixels), got %r" % text)
    if x < 0 or y < 0 or w < 1 or h < 1:
        raise argparse.ArgumentTypeError("crop %r: X, Y >= 0 and W, H >= 1" % text)
    return (x, y, w, h)


def bounded(kind, lo, hi):
    def check(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError("not a number: %r" % text)
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError("%r not in %s .. %s" % (text, lo, hi))
        return v
    return check


def options(argv):
    p = argparse.ArgumentParser(prog=PROGRAM, description=__doc__.split("\n\n")[0],
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--env", default="MountainCar-v0", help="Gymnasium environment id [%(default)s]")
    p.add_argument("--world", default="gym", help="this world's identity on the bus [%(default)s]")
    p.add_argument("--lcm-url", default="", help="LCM URL (default: LCM's own, LCM_DEFAULT_URL)")
    p.add_argument("--width", type=bounded(int, 1, 4096), default=40, help="image width [%(default)s]")
    p.add_argument("--height", type=bounded(int, 1, 4096), default=30, help="image height [%(default)s]")
    p.add_argument("--crop", type=parse_crop, default=None,
                   help="X,Y,W,H of the rendered frame to keep (default: all of it)")
    p.add_argument("--noise", type=bounded(float, 0.0, 10.0), default=0.0,
                   help="sensor noise sigma on intensities in [0, 1] [%(default)s]")
    p.add_argument("--seed", type=bounded(int, 0, 2**31 - 1), default=1,
                   help="training starts and the sensor noise [%(default)s]")
    p.add_argument("--eval-starts", type=bounded(int, 1, 1024), default=100,
                   help="evaluation episodes announced [%(default)s]")
    p.add_argument("--eval-seed", type=bounded(int, 0, 2**40), default=1000000,
                   help="evaluation episode i starts from reset(seed=EVAL_SEED + i) [%(default)s]")
    p.add_argument("--step-cap", type=bounded(int, 1, 1000000), default=None,
                   help="steps before a timeout (default: the environment's own limit)")
    p.add_argument("--success", choices=("terminal", "timeout", "none"), default=None,
                   help="a successful evaluation episode: terminal (it terminated), timeout (it "
                        "reached the step cap without), none (default: the environment's, "
                        "SUCCESS_RULES, else terminal)")
    p.add_argument("--success-return", type=bounded(float, -1e300, 1e300), default=None, metavar="R",
                   help="a successful evaluation episode is one whose return is at least R "
                        "(instead of --success)")
    p.add_argument("--explore-starts", action="store_true",
                   help="training starts (not the reseeded evaluation ones) in a state drawn "
                        "uniformly from the observation box (bounded, the state's shape)")
    p.add_argument("--first-episode", type=bounded(int, 1, 2**62), default=1, metavar="N",
                   help="the number of the first episode the agent does not number itself (a "
                        "resumed run's next one: exploring starts are drawn by it and by the "
                        "episode's number) [%(default)s]")
    p.add_argument("--check-options", action="store_true",
                   help="make the environment, check the options against it, start nothing")
    p.add_argument("--status-interval", type=bounded(float, 0.01, 3600), default=1.0,
                   help="seconds between heartbeats (task2_t and status_t) [%(default)s]")
    p.add_argument("--version", action="version", version="%s %s" % (PROGRAM, project_version()))
    opts = p.parse_args(argv)
    if opts.success is not None and opts.success_return is not None:
        p.error("--success and --success-return are two rules: give one")
    return opts


class Refused(ValueError):
    """The options do not fit the environment (a usage error: exit 2)."""


def open_env(opts, gym, np, max_actions):
    """The environment, its number of actions and, with --explore-starts, its observation box
    (low, high); refuses (Refused) what the options cannot serve."""
    env = gym.make(opts.env, render_mode="rgb_array")
    if not hasattr(env.action_space, "n"):
        raise ValueError("%s: actions are not discrete (%s)" % (opts.env, env.action_space))
    num_actions = int(env.action_space.n)
    if not 1 <= num_actions <= max_actions:
        raise ValueError("%s: %d actions, at most %d" % (opts.env, num_actions, max_actions))
    box = None
    if opts.explore_starts:
        space = env.observation_space
        low, high = (np.asarray(getattr(space, k, None), dtype=np.float64) for k in ("low", "high"))
        if low.ndim == 0 or low.shape != high.shape or not (np.isfinite(low).all() and np.isfinite(high).all()):
            raise Refused("--explore-starts: %s's observation space %s is not a bounded box" % (opts.env, space))
        env.reset(seed=opts.seed)  # the state exists after a reset (the first start seeds again)
        state = getattr(env.unwrapped, "state", None)
        if state is None or np.shape(state) != low.shape:
            raise Refused("--explore-starts: %s has no settable state of its observation box's shape %s "
                          "(env.unwrapped.state: %s)" % (opts.env, low.shape,
                                                         None if state is None else np.shape(state)))
        box = (low, high)
    return env, num_actions, box


class Sensor:
    """Rendered RGB frames to the task's grey images: crop, luma, area average, noise, 8 bits."""

    def __init__(self, np, width, height, crop, sigma, seed):
        self.np, self.width, self.height, self.crop, self.sigma = np, width, height, crop, sigma
        self.rng = np.random.default_rng(seed)

    def image(self, frame):
        np = self.np
        if self.crop:
            x, y, w, h = self.crop
            if y + h > frame.shape[0] or x + w > frame.shape[1]:
                raise ValueError("crop %s outside the %dx%d frame" % (self.crop, frame.shape[1], frame.shape[0]))
            frame = frame[y:y + h, x:x + w]
        rgb = frame[..., :3].astype(np.float64) / 255.0
        grey = rgb @ np.array([0.299, 0.587, 0.114])
        grey = self.area_average(grey)
        if self.sigma > 0:
            grey = np.clip(grey + self.rng.normal(0.0, self.sigma, grey.shape), 0.0, 1.0)
        return np.rint(grey * 255.0).astype(np.uint8)

    def area_average(self, grey):
        """Each output pixel the mean of the input area it covers (fractional edges weighted)."""
        np = self.np

        def weights(n_in, n_out):
            edges = np.arange(n_out + 1) * (n_in / n_out)
            pos = np.arange(n_in + 1)
            overlap = np.minimum(edges[1:, None], pos[None, 1:]) - np.maximum(edges[:-1, None], pos[None, :-1])
            m = np.clip(overlap, 0.0, None)
            return m / m.sum(axis=1, keepdims=True)

        rows = weights(grey.shape[0], self.height)
        cols = weights(grey.shape[1], self.width)
        return rows @ grey @ cols.T


class GymWorld:
    def __init__(self, opts, lcm, dfq, gym, np):
        self.o, self.lcm_mod, self.dfq, self.np = opts, lcm, dfq, np
        self.env, self.num_actions, self.box = open_env(opts, gym, np, dfq.task2_t.MAX_ACTIONS)
        limit = self.env.spec.max_episode_steps if self.env.spec else None
        self.step_cap = opts.step_cap or limit or 1000
        self.sensor = Sensor(np, opts.width, opts.height, opts.crop, opts.noise, opts.seed)
        self.lc = lcm.LCM(opts.lcm_url) if opts.lcm_url else lcm.LCM()
        self.counts = dict(received=0, published=0, malformed=0, out_of_sequence=0)
        self.episode, self.step, self.ended, self.last_obs = opts.first_episode - 1, 0, True, None
        self.started = time.time()
        self.seeded = False
        self.task = self.describe()
        self.lc.subscribe(dfq.channels.EPISODE_CONTROL, self.on_control)
        self.lc.subscribe(dfq.channels.ACTION, self.on_action)
        self.lc.subscribe(dfq.channels.STATUS_REQUEST, self.on_status_request)

    def describe(self):
        t = self.dfq.task2_t()
        t.version = self.dfq.task2_t.VERSION
        t.world, t.name = self.o.world, self.o.env
        t.num_actions = self.num_actions
        t.action_names = ACTION_NAMES.get(self.o.env, [str(a) for a in range(self.num_actions)])
        t.width, t.height, t.step_cap = self.o.width, self.o.height, self.step_cap
        t.eval_mode = self.dfq.task2_t.EVAL_SEEDED
        t.num_eval_starts, t.num_listed, t.eval_x, t.eval_y = self.o.eval_starts, 0, [], []
        t.eval_seed = self.o.eval_seed
        t.num_optimal, t.optimal_returns = 0, []
        t.state_names = STATE_NAMES.get(self.o.env, ["state 0", "state 1"])
        t.state_dim = len(t.state_names)
        t.success, t.success_return = self.success_rule()
        return t

    def success_names(self):
        """task2_t's success rules by the names the C side gives them (dfq_proto_task_success_text)."""
        t = self.dfq.task2_t
        return {"terminal": t.SUCCESS_TERMINAL, "timeout": t.SUCCESS_TIMEOUT, "none": t.SUCCESS_NONE,
                "return": t.SUCCESS_RETURN}

    def success_rule(self):
        """task2_t's success and success_return from --success, --success-return, the table."""
        if self.o.success_return is not None:
            return self.dfq.task2_t.SUCCESS_RETURN, self.o.success_return
        return self.success_names()[self.o.success or SUCCESS_RULES.get(self.o.env, "terminal")], 0.0

    def success_text(self):
        """The task's success rule in words, as dfq_proto_task_success_text writes it: terminal,
        timeout, none or return >= R."""
        name = {v: k for k, v in self.success_names().items()}[self.task.success]
        if self.task.success == self.dfq.task2_t.SUCCESS_RETURN:
            return "%s >= %g" % (name, self.task.success_return)
        return name

    def publish(self, channel, msg):
        msg.utime = int(time.time() * 1e6)
        self.lc.publish(channel, msg.encode())
        self.counts["published"] += 1

    def true_state(self, gym_obs):
        state = getattr(self.env.unwrapped, "state", None)
        values = list(state) if state is not None else list(self.np.ravel(gym_obs))
        values = [float(v) for v in values[:2]] + [0.0] * (2 - min(2, len(values)))
        return values

    def observe(self, gym_obs, action, reward, terminal, timeout):
        m = self.dfq.observation_t()
        m.episode, m.step, m.last_action = self.episode, self.step, action
        m.reward, m.terminal, m.timeout = float(reward), bool(terminal), bool(timeout)
        pixels = self.sensor.image(self.env.render())
        m.width, m.height = self.o.width, self.o.height
        m.num_pixels = m.width * m.height
        m.pixels = pixels.tobytes()
        m.noise_sigma, m.pixels_per_metre = self.o.noise, 0
        m.has_true_state = True
        m.true_x, m.true_y = self.true_state(gym_obs)
        self.last_obs = m
        self.publish(self.dfq.channels.OBSERVATION, m)

    def explore_start(self):
        """A training start anywhere in the observation box: the state drawn uniformly (from the
        seed and the episode's number, and for a resumed run's world also its --first-episode, so
        that no session draws another's starts even where their numbers meet; the sensor's noise
        is default_rng(seed)), set into the environment reset just before; its observation."""
        low, high = self.box
        key = [1, self.o.seed, self.episode]
        if self.o.first_episode > 1:
            key.append(self.o.first_episode)
        state = self.np.random.default_rng(key).uniform(low, high)
        old = self.env.unwrapped.state
        self.env.unwrapped.state = state.astype(getattr(old, "dtype", state.dtype))
        return state.astype(self.env.observation_space.dtype)

    def decode(self, kind, data):
        self.counts["received"] += 1
        try:
            return kind.decode(data)
        except (ValueError, struct.error, IndexError):
            self.counts["malformed"] += 1
            return None

    def on_control(self, channel, data):
        c = self.decode(self.dfq.episode_control_t, data)
        if c is None:
            return
        if c.mode != self.dfq.episode_control_t.START_RANDOM or (c.episode and c.episode <= self.episode):
            self.counts["malformed" if c.mode != self.dfq.episode_control_t.START_RANDOM else "out_of_sequence"] += 1
            return
        if c.reseed:
            seed = c.seed % (2**63)
        elif not self.seeded:
            seed = self.o.seed  # the first training start; later ones continue the stream
        else:
            seed = None
        self.seeded = True
        gym_obs, _ = self.env.reset(seed=seed)
        self.episode = c.episode or self.episode + 1
        if self.box is not None and not c.reseed:
            gym_obs = self.explore_start()
        self.step, self.ended = 0, False
        self.observe(gym_obs, -1, 0.0, False, False)

    def on_action(self, channel, data):
        a = self.decode(self.dfq.action_t, data)
        if a is None:
            return
        if not 0 <= a.action < self.num_actions:
            self.counts["malformed"] += 1
            return
        if a.episode == self.episode and a.step == self.step - 1 and self.last_obs is not None:
            self.lc.publish(self.dfq.channels.OBSERVATION, self.last_obs.encode())  # its answer was lost
            self.counts["published"] += 1
            return
        if self.ended or a.episode != self.episode or a.step != self.step:
            self.counts["out_of_sequence"] += 1
            return
        gym_obs, reward, terminated, truncated, _ = self.env.step(a.action)
        self.step += 1
        timeout = not terminated and (truncated or self.step >= self.step_cap)
        self.ended = bool(terminated or timeout)
        self.observe(gym_obs, a.action, reward, terminated, timeout)

    def on_status_request(self, channel, data):
        r = self.decode(self.dfq.status_request_t, data)
        if r is not None and r.daemon in ("", PROGRAM, self.o.world):
            self.heartbeat(r.request_id)

    def heartbeat(self, request_id=0):
        self.publish(self.dfq.channels.TASK, self.task)
        s = self.dfq.status_t()
        s.daemon, s.request_id, s.pid = self.o.world, request_id, os.getpid()
        s.uptime_us = int((time.time() - self.started) * 1e6)
        s.received, s.published = self.counts["received"], self.counts["published"]
        s.dropped_malformed, s.dropped_out_of_sequence = self.counts["malformed"], self.counts["out_of_sequence"]
        s.dropped_oversized = s.unknown = 0
        s.episode, s.step = self.episode, self.step
        s.detail = "%s, %d actions, %dx%d images" % (self.o.env, self.num_actions, self.o.width, self.o.height)
        self.publish(self.dfq.channels.STATUS, s)

    def run(self, stop):
        next_beat = 0.0
        while not stop():
            now = time.monotonic()
            if now >= next_beat:
                self.heartbeat()
                next_beat = now + self.o.status_interval
            try:
                self.lc.handle_timeout(int(min(100, max(1, (next_beat - now) * 1000))))
            except OSError:
                if not stop():  # a signal interrupts the wait: the loop then ends
                    raise


def main(argv):
    opts = options(argv)
    try:
        import lcm
        import numpy as np
        import gymnasium as gym
        import dfq
        import dfq.channels  # noqa: F401 (dfq.channels below)
    except ImportError as e:
        print("%s: %s (run tools/install-deps, which makes .venv/, and set PYTHONPATH to "
              "build/lcmtypes/python)" % (PROGRAM, e), file=sys.stderr)
        return 1
    stopping = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stopping.append(1))
    try:
        if opts.check_options:
            open_env(opts, gym, np, dfq.task2_t.MAX_ACTIONS)
            return 0
        world = GymWorld(opts, lcm, dfq, gym, np)
        print("%s: %s as world %r, %d actions, %dx%d images, step cap %d, success rule %s%s" % (
            PROGRAM, opts.env, opts.world, world.num_actions, opts.width, opts.height, world.step_cap,
            world.success_text(), ", exploring training starts" if world.box is not None else ""),
            file=sys.stderr, flush=True)
        world.run(lambda: bool(stopping))
    except Refused as e:
        print("%s: %s" % (PROGRAM, e), file=sys.stderr)
        return 2
    except (ValueError, OSError, gym.error.Error) as e:
        print("%s: %s" % (PROGRAM, e), file=sys.stderr)
        return 1
    print("%s: stopped (%s)" % (PROGRAM, ", ".join("%s %d" % kv for kv in world.counts.items())),
          file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
