"""Plots.  The only sub-package that imports matplotlib; each function takes ``ax=None`` and
returns the Axes, and none calls ``plt.show()``.  One module per kind of picture."""
