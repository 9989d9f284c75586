"""The CLI's usage error: the lowest room of the CLI, which parser and commands share."""

from __future__ import annotations

__all__ = ["UsageError"]


class UsageError(Exception):
    """Raised instead of argparse's own exit, so that main() decides."""
