"""quadopt's figures, in one style: a primitive (path, rotor forces, thrust), feasibility maps and
boundaries (the paper's Figs. 4-6), a repair beside its intent, a show, a song's beats with a
show laid on them, and simulated flights (Fig. 7).

Every function returns matplotlib objects made without pyplot; save them with :func:`save_figure`
(PNG, SVG or PDF by extension).
"""

from quadopt.plot.figures import *  # noqa: F401,F403
from quadopt.plot.figures import __all__ as _figures_all
from quadopt.plot.flight import *  # noqa: F401,F403
from quadopt.plot.flight import __all__ as _flight_all
from quadopt.plot.maps import *  # noqa: F401,F403
from quadopt.plot.maps import __all__ as _maps_all
from quadopt.plot.music import *  # noqa: F401,F403
from quadopt.plot.music import __all__ as _music_all
from quadopt.plot.show import *  # noqa: F401,F403
from quadopt.plot.show import __all__ as _show_all
from quadopt.plot.style import style_context  # noqa: F401

__all__ = (list(_figures_all) + list(_flight_all) + list(_maps_all) + list(_show_all) + list(_music_all)
           + ["style_context"])
