"""Figures (matplotlib, Agg backend). Model code never imports this package."""

import matplotlib

matplotlib.use("Agg")
