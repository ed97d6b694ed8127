"""Resource limits a user can raise: the sizes beyond which quadopt refuses rather than exhausts memory.

What each limit guards against (issue 12): ``check`` at N = 2000 harmonics took 5 GB and 25 s, and
N = 5000 was a MemoryError (the grid grows as N samples per period, each costing N harmonics);
``repair`` at N = 500 asked for 537 GB, and its time grows steeply with N (IPOPT's samples and
unknowns both grow with N). ``benchmarks/bench_limits.py`` measures the cost below the defaults in whole
processes (``benchmarks/results/limits.md``): on the 2-core reference machine, under load, a check at
N = 500 took 5.6 s and 0.42 GB; a repair at N = 10 took 150 s and at N = 12 940 s, both under 0.15 GB,
so below repair_harmonics the wait, not the memory, is what grows.

The defaults keep every call under about 1 GB. Raise a limit for one process with
:func:`set_limits` (``quadopt.set_limits(check_harmonics=2000)``) or, for the command line, with the
environment variable named in the error (``QUADOPT_CHECK_HARMONICS=2000 quadopt check big.toml``).
"""

from __future__ import annotations

import dataclasses
import os

from quadopt.errors import InvalidInput

__all__ = ["LimitExceeded", "Limits", "get_limits", "set_limits"]


class LimitExceeded(InvalidInput):
    """A request beyond a :class:`Limits` setting; the message names the setting and how to raise it."""

    def __init__(self, field: str, value: object, setting: str, limit: int, what: str):
        self.setting = setting
        env = _ENV[setting]
        super().__init__(field, value, f"at most {limit} {what} (quadopt.limits.Limits.{setting}; raise "
                                       f"it with quadopt.set_limits({setting}=...) or the environment "
                                       f"variable {env})")


@dataclasses.dataclass(frozen=True)
class Limits:
    """The size limits (see the module's table for what each costs).

    Attributes
    ----------
    check_harmonics : int
        Most harmonics N of a primitive :func:`quadopt.check` accepts (memory ~ N^2).
    repair_harmonics : int
        Most harmonics N of an intent :func:`quadopt.repair` accepts (the NLP's samples and unknowns
        both grow with N).
    check_samples : int
        Most samples of the checker's adaptive grid on one smooth piece of a path; a path that
        needs more is reported as not certified (never feasible), naming this limit. A periodic
        path needs one period: check one period rather than raising this for many.
    """

    check_harmonics: int = 500
    repair_harmonics: int = 20
    check_samples: int = 200_000

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, bool) or not isinstance(v, int) or v < 1:
                raise InvalidInput(f"Limits.{f.name}", v, "an integer >= 1")


_ENV = {"check_harmonics": "QUADOPT_CHECK_HARMONICS", "repair_harmonics": "QUADOPT_REPAIR_HARMONICS",
        "check_samples": "QUADOPT_CHECK_SAMPLES"}


def _from_environment() -> Limits:
    changes = {}
    for name, env in _ENV.items():
        text = os.environ.get(env)
        if text is None:
            continue
        try:
            changes[name] = int(text)
        except ValueError as e:
            raise InvalidInput(env, text, "an integer >= 1 (environment variable)") from e
    return Limits(**changes)


_CURRENT: Limits | None = None


def get_limits() -> Limits:
    """The limits in force: :func:`set_limits`'s, else the defaults with the environment's overrides."""
    global _CURRENT
    if _CURRENT is None:
        _CURRENT = _from_environment()
    return _CURRENT


def set_limits(**changes: int) -> Limits:
    """Change some limits for this process; returns the previous ones (pass them back to restore:
    ``old = set_limits(check_harmonics=2000); ...; set_limits(**dataclasses.asdict(old))``)."""
    global _CURRENT
    old = get_limits()
    unknown = set(changes) - set(_ENV)
    if unknown:
        raise InvalidInput("set_limits", sorted(unknown)[0], "one of " + ", ".join(_ENV))
    _CURRENT = dataclasses.replace(old, **changes)
    return old


def within_limit(field: str, n: int, setting: str, what: str = "harmonics") -> None:
    """Raise :class:`LimitExceeded` if ``n`` exceeds the limit ``setting``."""
    limit = getattr(get_limits(), setting)
    if n > limit:
        raise LimitExceeded(field, f"N = {n} {what}", setting, limit, what)
