"""The World seam, as the worlds import it; defined in the core so the episode can name it."""

from colearn_cli.core.world import Until, World, WorldError

__all__ = ["Until", "World", "WorldError"]
