"""``self_tuning_system``: the four nodes in one process on one executor."""

from typing import List, Optional

from .block_observer import BlockObserverNode
from .block_root_controller import BlockRootControllerNode
from .ml_identifier import MlIdentifierNode
from .plant_simulator import PlantSimulatorNode

__all__ = ['main']


def main(args: Optional[List[str]] = None) -> int:
    """Run plant, identifier, observer and controller together."""
    from .common import run
    return run([PlantSimulatorNode, MlIdentifierNode, BlockObserverNode,
                BlockRootControllerNode], args)


if __name__ == '__main__':
    raise SystemExit(main())
