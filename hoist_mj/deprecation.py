"""Renamed keyword arguments: the old name keeps working for one release, with a ``DeprecationWarning``.

One name per meaning (issue 20, item 4): ``plant`` is a plant object and ``plant_kind`` a registry name
(``hoist_mj.sim.plants.PLANTS``); ``progress`` is a callback and ``show_progress`` the switch of a
progress bar.  A public function whose keyword changed is wrapped with :func:`renamed_keywords`, so
scripts written against the old name run, and are told the new one.
"""

from __future__ import annotations

import functools
import warnings


def renamed_keywords(**old_to_new: str):
    """Decorator: ``@renamed_keywords(plant="plant_kind")`` accepts ``plant=`` as ``plant_kind=``.

    The old keyword warns (``DeprecationWarning`` naming the new one, pointing at the caller); both
    at once is a ``TypeError``, as for any keyword given twice.  The signature shown
    (``inspect.signature``, ``help``) is the new one.
    """

    def wrap(func):
        name = func.__qualname__

        @functools.wraps(func)
        def call(*args, **kwargs):
            for old, new in old_to_new.items():
                if old in kwargs:
                    if new in kwargs:
                        raise TypeError(f"{name}() got both {old}= (deprecated) and {new}=: give {new}= only")
                    warnings.warn(f"{name}(): the keyword {old}= is deprecated, use {new}=", DeprecationWarning,
                                  stacklevel=2)
                    kwargs[new] = kwargs.pop(old)
            return func(*args, **kwargs)

        return call

    return wrap
