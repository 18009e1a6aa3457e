"""cricket-batch: when should a track-legged robot stop rolling and start walking?"""

__version__ = "0.1.0"
