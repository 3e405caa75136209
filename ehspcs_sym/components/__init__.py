"""The paper's components, eqs. (1)-(14), and the real machine's nonlinear ones (valves, stops, friction,
accumulator, loads): each states its equations and contributes a bond-graph fragment.

:func:`default_library` returns the library the model format uses; a
library is an ordinary object, passed to the parser, never a global.
"""

from ehspcs_sym.components.base import ComponentLibrary, ComponentParameter, ComponentType, Port, default_library

__all__ = ["ComponentLibrary", "ComponentParameter", "ComponentType", "Port", "default_library"]
