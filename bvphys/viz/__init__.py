"""Pictures: pygame-ce rendering (``render``), GIF/MP4/PNG export (``video``), matplotlib
figures (``plots``), the render command and live viewer (``viewer``). pygame and
matplotlib are imported lazily, inside the functions that draw. Never imports
``learn``, ``experiments`` or ``cli``."""
