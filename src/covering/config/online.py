"""Online discovery (the paper's Section 4.2): options learned during training."""

from __future__ import annotations

from dataclasses import dataclass

from covering.config.fields import arg, require, require_choice

ONLINE_DATA = ("all", "recent")
ONLINE_KEEP = ("all", "latest")


@dataclass(frozen=True)
class OnlineConfig:
    """When the online agent builds its options and from which of its transitions."""

    option_interval: int = arg(2000, "primitive steps between new options (the paper: 2000)")
    data: str = arg("all", "the transitions f and the option policy learn from: all (every "
                           "one the agent has seen) or recent (the last option_interval)",
                    choices=ONLINE_DATA)
    keep: str = arg("all", "the options the agent holds: all it has built (up to the run's "
                           "options), or only the latest, each new one in the place of the one "
                           "before", choices=ONLINE_KEEP)

    def __post_init__(self):
        require(self.option_interval > 0,
                f"option_interval must be positive, got {self.option_interval}")
        require_choice("data", self.data, ONLINE_DATA)
        require_choice("keep", self.keep, ONLINE_KEEP)
