"""The MuJoCo point tasks: offline discovery and one run of the point task."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import NamedTuple

from covering.config.diayn import POINT_DIAYN, DIAYNConfig
from covering.config.fields import (
    OPTION_REWARDS,
    PINBALL_METHODS,
    TRAP_ORIENTATIONS,
    arg,
    require,
    require_agent_fields,
    require_choice,
    require_percentile,
)
from covering.config.learners import DDPGConfig, DQNConfig, EigenConfig
from covering.config.online import OnlineConfig

POINT_F_INPUTS = ("without-time", "observation", "position", "positions")
TRAP_HANDLING = ("kept", "excluded", "unrewarded")
INITIATIONS = ("complement", "outside-traps")
OPTION_DATA = ("all", "outside-traps")
RESTARTS = ("never", "traps")
LATER_ENDS = ("one", "both")
OPENINGS = ("none", "previous", "all")
WALKS = ("options", "primitives")


class OptionSettings(NamedTuple):
    """What one option's f and set are made with (`PointDiscoveryConfig.for_option`)."""

    k: float
    f_inputs: str
    orient: str
    data: str


@dataclass(frozen=True)
class PointDiscoveryConfig:
    """Offline discovery in the point tasks (the paper's Section 4.1): per option, episodes of
    the uniform random behaviour over primitives and the options so far, f (eta 1 in the
    paper), the termination set at the k-th percentile, and a DDPG option policy."""

    episodes: int = arg(200, "episodes sampled before each option")
    steps: int = arg(2000, "steps per episode")
    k: float = arg(10.0, "percentile of f below which an option terminates (0-100)")
    later_k: float = arg(-1.0, "percentile k of the options after the first (0-100; negative: "
                               "k, every option alike, as Algorithm 1): a region the data "
                               "seldom reaches, like PointFall's far side, can be the set of "
                               "a later option only at a k below its share of the states")
    later_f_inputs: str = arg("same", "what the f of the options after the first is learned "
                                      "over: same (f_inputs) or one of f_inputs' choices",
                              choices=("same", *POINT_F_INPUTS))
    later_orient: str = arg("same", "sign of the f of the options after the first: same "
                                    "(orient) or one of orient's choices",
                            choices=("same", *TRAP_ORIENTATIONS))
    first_data: str = arg("all", "what the first option is made from: all (Algorithm 1: "
                                 "every transition) or outside-traps (as later_data: f, beta' "
                                 "and the goal reward from the transitions in none of the "
                                 "data's traps, where f's end would otherwise be a trap, like "
                                 "PointFall's robot fallen into the chasm)",
                          choices=OPTION_DATA)
    later_data: str = arg("all", "what the options after the first are made from: all "
                                 "(Algorithm 1: every transition) or outside-traps (f, beta' "
                                 "and the goal reward from the transitions in none of the "
                                 "data's traps, found as for traps excluded: a trap the "
                                 "behaviour falls into and cannot leave, like PointFall's "
                                 "chasm, is otherwise what f separates first)",
                          choices=OPTION_DATA)
    later_ends: str = arg("one", "how the options after the first are made: one (each from "
                                 "a sample of its own, its set at one end of its f, "
                                 "Algorithm 1) or both (in pairs: the second of a pair, the "
                                 "third option, the fifth..., is the first's other end, its "
                                 "set at the k-th percentile of -f over the same data, with a "
                                 "policy of its own; as covering options join both ends of "
                                 "the Fiedler vector, where the orientation can pick the "
                                 "wrong one)", choices=LATER_ENDS)
    later_opening: str = arg("none", "how each episode sampled for the options after the "
                                     "first opens: none (Algorithm 1: the random behaviour "
                                     "from the first step), previous (the option before it "
                                     "is run first, to its set or its cap, and the random "
                                     "behaviour goes on from there: the walk starts where the "
                                     "last option leads, like PointFall's far side past the "
                                     "bridge option 1 builds) or all (each option so far "
                                     "in turn, the first from the episode's start: the walk "
                                     "starts where the chain of options leads)",
                              choices=OPENINGS)
    later_walk: str = arg("options", "what the random behaviour of the options after the "
                                     "first picks among: options (Algorithm 1: primitives "
                                     "and each option so far) or primitives (primitives "
                                     "alone: after an opening, the walk goes on from where "
                                     "the options lead instead of being pulled back to "
                                     "their sets, each of which a random pick of its option "
                                     "returns to)", choices=WALKS)
    later_restart: str = arg("never", "where the episodes sampled for the options after the "
                                      "first restart: never (Algorithm 1: at the goal and the "
                                      "time limit) or traps (also where they fall into a trap "
                                      "of a first sample, which then is sampled again with the "
                                      "same steps: a trap would otherwise hold most of them)",
                             choices=RESTARTS)
    first_policy_fits: int = arg(1, "DDPG fits of the first option's policy, each from a "
                                    "generator of its own, the one kept that arrives in its "
                                    "termination set from the start most often without "
                                    "falling (20 tries each, 5% random actions; the first "
                                    "fit on a tie): 1 is one fit, Algorithm 1's. A policy "
                                    "learned offline can miss its set, or arrive only by "
                                    "falling into PointFall's chasm")
    orient: str = arg("away", "sign of f: away (termination set away from the start), toward, "
                              "none, farthest (the set the behaviour enters later), or "
                              "distant (the end of f farther in f from the start: away "
                              "without the median, which an agent's trap can crowd), or "
                              "latest (as farthest, by the mean first entry: where most "
                              "episodes enter neither set), or latest-untrapped (as latest, "
                              "each candidate set drawn from and entered in the states outside "
                              "the data's traps: the part the goal reward pays for; where "
                              "traps are found)",
                      choices=TRAP_ORIENTATIONS)
    option_reward: str = arg("goal", "reward of the option policies: goal (+1 on entering the "
                                     "termination set, terminal there; targets clipped to "
                                     "[0, 1]) or pseudo (the paper's f(s) - f(s'))",
                             choices=OPTION_REWARDS)
    max_option_steps: int = arg(500, "cap on one option run, in primitive steps (0: no cap)")
    f_inputs: str = arg("without-time", "what f is learned over: the observation without its "
                                        "time feature (the default: from a fixed start, time "
                                        "is what a random walk changes most slowly, and a set "
                                        "of late states cannot be reached), the whole "
                                        "observation, the position (x, y) alone, or "
                                        "positions (x, y and the block's x, y, z)",
                        choices=POINT_F_INPUTS)
    action_repeat: int = arg(1, "steps the random behaviour holds each primitive action (1: "
                                "a new one every step, Algorithm 1's uniform random walk)")
    policy_inputs: str = arg("observation", "what the option policies see: the whole "
                                            "observation, the observation without its time "
                                            "feature, or the position (x, y) alone",
                             choices=POINT_F_INPUTS)
    traps: str = arg("kept", "kept: the termination set may lie in a trap; excluded: find the "
                             "data's traps (covering.traps: regions the behaviour never leaves, "
                             "like PointFall's chasm) and draw beta' and the goal reward from "
                             "the states outside them; unrewarded: beta' over all states "
                             "(Algorithm 1's), the goal reward only for entries outside them",
                     choices=TRAP_HANDLING)
    initiation: str = arg("complement", "where an option may start: complement (Algorithm 1: "
                                        "everywhere outside its termination set) or "
                                        "outside-traps (nor in the data's traps, found as "
                                        "for traps excluded: an option started in the "
                                        "chasm can reach nothing)", choices=INITIATIONS)
    trap_inputs: str = arg("positions", "what the trap finder clusters states over (where "
                                        "traps are found): positions (the robot's x, y and the "
                                        "block's x, y, z where observed: where things are, "
                                        "not how fast they move), or as f_inputs",
                           choices=POINT_F_INPUTS)
    trap_clusters: int = arg(200, "k-means clusters the trap finder's states are (where "
                                  "traps are found)")
    trap_tolerance: float = arg(0.2, "share of a state's followers that may fail to come back "
                                     "to it with the state still counted as in a trap (where "
                                     "traps are found)")
    trap_dwell: int = arg(100, "steps the behaviour must go on for after visiting a state, "
                               "median over its visits, for the state to count as in a trap "
                               "(where traps are found)")

    def __post_init__(self):
        require_choice("f_inputs", self.f_inputs, POINT_F_INPUTS)
        require_choice("traps", self.traps, TRAP_HANDLING)
        require_choice("initiation", self.initiation, INITIATIONS)
        require(self.traps == "kept" or self.option_reward == "goal",
                f"traps {self.traps} changes the goal reward only: set option_reward goal, got "
                f"{self.option_reward}")
        require_choice("trap_inputs", self.trap_inputs, POINT_F_INPUTS)
        require(self.trap_clusters >= 2 and self.trap_dwell >= 1
                and 0 <= self.trap_tolerance < 1,
                f"trap_clusters must be at least 2, trap_dwell at least 1 and trap_tolerance in "
                f"[0, 1), got {self.trap_clusters}, {self.trap_dwell} and "
                f"{self.trap_tolerance}")
        require_choice("policy_inputs", self.policy_inputs, POINT_F_INPUTS)
        require(self.episodes > 0 and self.steps > 0,
                 f"episodes and steps must be positive, got {self.episodes} and {self.steps}")
        require(self.first_policy_fits >= 1,
                f"first_policy_fits must be at least 1, got {self.first_policy_fits}")
        require(self.action_repeat >= 1,
                 f"action_repeat must be at least 1, got {self.action_repeat}")
        require_percentile(self.k)
        require(self.later_k < 0 or 0 <= self.later_k <= 100,
                f"later_k must be in [0, 100] (negative: k), got {self.later_k}")
        require_choice("later_f_inputs", self.later_f_inputs, ("same", *POINT_F_INPUTS))
        require_choice("later_orient", self.later_orient, ("same", *TRAP_ORIENTATIONS))
        require_choice("first_data", self.first_data, OPTION_DATA)
        require_choice("later_data", self.later_data, OPTION_DATA)
        require_choice("later_restart", self.later_restart, RESTARTS)
        require_choice("later_ends", self.later_ends, LATER_ENDS)
        require_choice("later_opening", self.later_opening, OPENINGS)
        require_choice("later_walk", self.later_walk, WALKS)
        for name, data in (("first_data", self.first_data), ("later_data", self.later_data)):
            require(data == "all" or self.option_reward == "goal",
                    f"{name} {data} changes the goal reward: set option_reward goal, got "
                    f"{self.option_reward}")
        require_choice("orient", self.orient, TRAP_ORIENTATIONS)
        for index, name in ((0, "orient"), (1, "later_orient")):
            require(self.for_option(index).orient != "latest-untrapped"
                    or self.finds_traps(index),
                    f"{name} latest-untrapped compares sets outside the data's traps, which "
                    f"are found only with traps excluded or unrewarded (or the option's "
                    f"first_data or later_data outside-traps): set one of them")
        require_choice("option_reward", self.option_reward, OPTION_REWARDS)
        require(self.max_option_steps >= 0,
                 f"max_option_steps must be >= 0 (0: no cap), got {self.max_option_steps}")

    def without_later(self) -> PointDiscoveryConfig:
        """These settings with the later_ ones at their defaults: all the first option reads
        (so it is cached once for every choice of them)."""
        return dataclasses.replace(self, **{f.name: f.default for f in dataclasses.fields(self)
                                            if f.name.startswith("later_")})

    def other_end(self, index: int) -> bool:
        """Whether option `index` is the other end of option `index - 1`'s f (later_ends)."""
        return self.later_ends == "both" and index >= 2 and index % 2 == 0

    def opening(self, options: tuple) -> tuple:
        """The options an episode sampled for an option after the first runs first, given the
        options so far (later_opening)."""
        return {"none": (), "previous": options[-1:], "all": options}[self.later_opening]

    def finds_traps(self, index: int) -> bool:
        """Whether option `index` needs its data's traps: traps not kept, or made from the
        data outside them."""
        return self.traps != "kept" or self.for_option(index).data == "outside-traps"

    def for_option(self, index: int) -> OptionSettings:
        """The k, f inputs, orientation and data of option `index` (0: the first, which the
        later_ settings leave alone, its data first_data's)."""
        if index == 0:
            return OptionSettings(self.k, self.f_inputs, self.orient, self.first_data)
        return OptionSettings(self.k if self.later_k < 0 else self.later_k,
                              self.f_inputs if self.later_f_inputs == "same"
                              else self.later_f_inputs,
                              self.orient if self.later_orient == "same" else self.later_orient,
                              self.later_data)


POINT_TASKS = ("maze", "push", "fall")


@dataclass(frozen=True)
class PointRunConfig:
    """One run of the point tasks offline (the paper's Section 4.1, Figure 3f-h): options
    discovered first (dco), then a double-DQN high level over a fixed set of primitive actions
    plus the options learns the task."""

    task: str = arg("maze", "maze (PointMaze), push (PointPush) or fall (PointFall)",
                    choices=POINT_TASKS)
    method: str = arg("dco", "flat (primitives only), base-pretrained (flat, first trained on "
                             "the task for options x discovery episodes), dco (options "
                             "discovered first), dco-online (options discovered while "
                             "learning, from the agent's own transitions) or diayn (DIAYN's "
                             "skills pretrained first, used as options)",
                      choices=PINBALL_METHODS)
    options: int = arg(3, "options to discover (dco; dco-online: the most it builds); "
                          "base-pretrained pretrains for options x discovery.episodes episodes")
    observe_block: bool = arg(True, "observe the block's (x, y, z) in PointPush and PointFall "
                                    "(PointMaze has none): without it the state of the task, "
                                    "and so f, cannot see whether the block has moved")
    episodes: int = arg(100, "episodes of learning the task")
    max_steps: int = arg(2000, "time limit of an episode (truncation, not termination)")
    discovery: PointDiscoveryConfig = arg(PointDiscoveryConfig(), "offline discovery")
    eigen: EigenConfig = arg(EigenConfig(eta=1.0), "how f is learned (the paper: eta = 1)")
    dqn: DQNConfig = arg(DQNConfig(train_every=4), "the high level's double DQN (the paper's "
                                                    "Appendix A.2; one update per 4 decisions, "
                                                    "as Mnih et al. 2015: the paper is silent, "
                                                    "and one per decision would take 4 times "
                                                    "the time)")
    ddpg: DDPGConfig = arg(DDPGConfig(), "the option policies' DDPG (proxy settings)")
    replay: int = arg(200_000, "transitions the high level's replay holds")
    option_steps: int = arg(0, "cap on one option run when the high level picks it, in "
                               "primitive steps (0: the options' own cap, "
                               "discovery.max_option_steps); discovery and the options' "
                               "tries from the start keep their own")
    online: OnlineConfig = arg(OnlineConfig(), "dco-online: when options are built, and from "
                                               "what (discovery's sampling settings unused)")
    diayn: DIAYNConfig = arg(POINT_DIAYN, "diayn: the skills' pretraining, the paper's "
                                          "point-task networks (the agent gets the first "
                                          "`options` of diayn.skills)")

    def __post_init__(self):
        require_choice("task", self.task, POINT_TASKS)
        require_agent_fields(self)
        require(self.method != "diayn" or self.options <= self.diayn.skills,
                f"method diayn with options {self.options} needs at least that many skills, "
                f"got diayn.skills {self.diayn.skills}")
        require(self.method != "dco-online" or (self.discovery.later_ends == "one"
                                                 and self.discovery.first_policy_fits == 1
                                                 and self.discovery.later_opening == "none"
                                                 and self.discovery.later_walk == "options"),
                "dco-online builds each option from the agent's own data: discovery.later_ends "
                "both, later_opening, later_walk primitives and first_policy_fits above 1 are "
                "offline only, leave them at one, none, options and 1")
        require(self.option_steps >= 0,
                 f"option_steps must be >= 0 (0: the options' own cap), got {self.option_steps}")
        require(self.replay >= self.dqn.batch_size,
                 f"replay must hold at least a minibatch ({self.dqn.batch_size}), got "
                 f"{self.replay}")
