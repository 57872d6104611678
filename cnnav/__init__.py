"""cnnav: Turing-pattern perception (RD-CNN) and motor-map learning for robot navigation."""

__version__ = "0.1.0"
