"""The real-time viewer: a USD scene in the browser (three.js), with the reference shader."""

__all__: list[str] = []
