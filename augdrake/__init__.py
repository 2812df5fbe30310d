"""augdrake: a faster-than-real-time hybrid underwater glider simulator on Drake.

Everything that is not a Drake system lives in this package; the LeafSystems are in
``augdrake.systems`` and the diagram builders in ``augdrake.diagrams``.
"""

__version__ = "0.1.0"
