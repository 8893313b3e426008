"""What a chapter's notebook uses besides the mathematics: gain-slider panels and glued numbers."""

from .glue import glue_num
from .panel import GainPanel, log_slider, slider

__all__ = ["glue_num", "GainPanel", "log_slider", "slider"]
