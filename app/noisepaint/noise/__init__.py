"""Noise families. Gabor noise is the heart; the classic noises join it for comparison."""
from .gabor import GaborNoise

__all__ = ["GaborNoise"]
