"""The device's parameter values: the running configuration, what waits for a reset, and
the check of a change against the whole set (the rules of :mod:`.spec`: ``live`` applies
now, ``reset`` at the next reset, ``restart`` never while running). A change is proposed,
tried by the device (:func:`.limits.trial`), then committed."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from fuzzy_hdc_ros.device import config as configs
from fuzzy_hdc_ros.device.spec import LIVE, RESET, all_specs
from fuzzy_hdc_ros.errors import InvalidInputError, closest_hint
from fuzzy_hdc_ros.models.base import ModelSpec


@dataclass(frozen=True)
class Proposal:
    """A checked change not taken yet: every value, the configuration to run now (live
    changes) and the one the next reset would start (reset changes)."""

    values: Mapping[str, Any]
    now: configs.Config | None
    at_reset: configs.Config | None


@dataclass(frozen=True)
class Change:
    """The outcome of a parameter change: accepted or not (with the reason), the names that
    apply now and those that apply at the next reset."""

    ok: bool
    reason: str = ""
    live: tuple[str, ...] = ()
    later: tuple[str, ...] = ()


class Settings:
    """``cfg``: the running configuration; ``values``: every value asked for (``cfg``'s
    plus the pending ones). InvalidInputError when ``values`` do not build."""

    def __init__(self, model: ModelSpec, values: Mapping[str, Any]) -> None:
        self.model = model
        self.specs = all_specs(model)
        self._apply = {s.name: s.apply for s in self.specs}
        self.cfg = configs.build(model, self.specs, values)
        self.values: dict[str, Any] = dict(self.cfg.values)

    def pending(self) -> set[str]:
        """Parameters changed since the last reset that apply at the next one."""
        return {
            n for n, a in self._apply.items() if a == RESET and self.values[n] != self.cfg.values[n]
        }

    def propose(self, changes: Mapping[str, Any]) -> tuple[Change, Proposal | None]:
        """Check ``changes``: the complete set they give must build. Nothing is taken until
        :meth:`commit`; the proposal holds the configuration to run now (None when no live
        parameter changed) and the one the next reset would start (None when no reset
        parameter changed)."""
        unknown = [n for n in changes if n not in self._apply]
        if unknown:
            hints = [f"{n!r}{closest_hint(n, self._apply)}" for n in unknown]
            return Change(False, f"unknown parameter(s) {', '.join(hints)}"), None
        fixed = sorted(n for n in changes if self._apply[n] not in (LIVE, RESET))
        if fixed:
            return Change(False, f"read-only parameter(s) {fixed}: restart to change"), None
        live = {n: v for n, v in changes.items() if self._apply[n] == LIVE}
        later = tuple(sorted(n for n in changes if self._apply[n] == RESET))
        try:
            proposed = {**self.values, **changes}
            full = configs.build(self.model, self.specs, proposed)  # the whole set is valid
            now = configs.build(self.model, self.specs, {**self.cfg.values, **live})
        except InvalidInputError as exc:
            return Change(False, str(exc)), None
        except Exception as exc:
            return Change(False, f"invalid: {exc}"), None
        change = Change(True, live=tuple(sorted(live)), later=later)
        return change, Proposal(full.values, now if live else None, full if later else None)

    def commit(self, proposal: Proposal) -> configs.Config | None:
        """Take a proposal's values; the configuration to run now (None: no live change)."""
        self.values = dict(proposal.values)
        return proposal.now

    def for_reset(self) -> configs.Config:
        """The configuration of every value asked for (InvalidInputError if it does not
        build: it did when it was taken)."""
        return configs.build(self.model, self.specs, self.values)
