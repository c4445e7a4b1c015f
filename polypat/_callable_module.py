"""A module that is also the function it is named after (``polypat.batch``).

``polypat.batch`` is both a module (``polypat.batch.BatchResult``) and the function
``polypat.batch(configs)``. Python sets a package attribute to the submodule whenever the
submodule is first imported (``import polypat.batch``), so an attribute holding the function
would turn into the module depending on import order. Instead the module itself is made
callable: ``polypat.batch`` is always the module and calling it calls its function.
(``polypat.optimize`` is a plain function: its package is :mod:`polypat.optimization`.)
"""

from __future__ import annotations

import inspect
import sys
import types


class _CallableModule(types.ModuleType):
    """A module whose call is the call of its function ``__polypat_call__``."""

    def __call__(self, *args, **kwargs):
        return getattr(self, self.__polypat_call__)(*args, **kwargs)


def make_callable(module_name: str, function_name: str) -> None:
    """Make the module ``module_name`` callable as its function ``function_name``.

    Parameters
    ----------
    module_name : str
        A module in ``sys.modules`` (call this at the end of the module itself).
    function_name : str
        The module's function that calling the module calls; its signature is the module's
        (``inspect.signature``, Jupyter's ``?``).
    """
    module = sys.modules[module_name]
    function = getattr(module, function_name)
    module.__polypat_call__ = function_name
    module.__signature__ = inspect.signature(function)
    module.__class__ = _CallableModule
