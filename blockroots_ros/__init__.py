"""blockroots_ros: self-tuning MIMO control by block-root (solvent) assignment."""

__version__ = '0.1.0'
