"""Optional inputs a diagram says it connects (shared by the per-tick systems)."""

from __future__ import annotations


class ConnectedInputs:
    """A LeafSystem mixin: optional inputs the diagram has said it connects are read without
    a ``HasValue`` check, which evaluates the source as the read then does again (~2 us in a
    run, measured), once or twice a tick per input."""

    _connected: frozenset = frozenset()

    def mark_connected(self, *names: str) -> None:
        """Say that the diagram connects these optional inputs, so they always hold a value.
        A name the system does not have fails here; a marked input left unconnected raises
        when read (no silent "not given")."""
        for name in names:
            self.GetInputPort(name)
        self._connected = self._connected | frozenset(names)

    def holds_value(self, name: str, port, context) -> bool:
        """``port.HasValue(context)``, without its evaluation for a marked input ``name``."""
        return name in self._connected or port.HasValue(context)
