"""olaf: teach a robot by talking to it (interactive robot learning from verbal correction)."""

__version__ = "0.1.0"
