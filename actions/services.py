"""What a skill's behaviours may use: the agent's senses and motor command, its own PPS graph,
its perception, the registered features, and what earlier stages learned.  No ground truth."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ppsframework.body import AgentView
from ppsframework.choices import LearnedChoices
from ppsframework.graph import PPSGraph
from ppsframework.representation import Perception


@dataclass
class WatchParams:
    """The innate change detector used while moving (the learned part is the IOU boundary)."""

    pixel_threshold: int = 40
    """A pixel changed when a colour channel differs from the home percept by more than this."""
    min_fraction: float = 0.15
    """A mask changed significantly when this fraction of its pixels changed ..."""
    min_pixels: int = 3
    """... and at least this many."""


@dataclass
class Services:
    agent: AgentView
    graph: PPSGraph
    perception: Perception
    features: dict[str, Any]
    learned: LearnedChoices
    """What earlier stages learned (a dict in the checkpoint form is converted on creation)."""
    rng: np.random.Generator
    watch: WatchParams = field(default_factory=WatchParams)
    aperture: float = 1.0
    max_retries: int = 12
    stop_on_reflex: bool | None = None
    """Stop the arm when the reflex fires (None: the body's default)."""

    def __post_init__(self):
        self.learned = LearnedChoices.from_dict(self.learned)
