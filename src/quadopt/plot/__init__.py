"""quadopt's figures, in one style: a primitive (path, rotor forces, thrust), feasibility maps and
boundaries (the paper's Figs. 4-6), a repair beside its intent, and a show.

Every function returns matplotlib objects made without pyplot; save them with :func:`save_figure`
(PNG, SVG or PDF by extension).
"""

from .figures import *  # noqa: F401,F403
from .figures import __all__ as _figures_all
from .maps import *  # noqa: F401,F403
from .maps import __all__ as _maps_all
from .show import *  # noqa: F401,F403
from .show import __all__ as _show_all
from .style import style_context  # noqa: F401

__all__ = list(_figures_all) + list(_maps_all) + list(_show_all) + ["style_context"]
