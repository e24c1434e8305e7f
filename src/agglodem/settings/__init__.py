"""Every user setting defined once: `Setting` (schema.py), the list (definitions.py), the API
objects from named values (resolve.py), and docs/options.md (docs.py:
`python -m agglodem.settings.docs > docs/options.md`)."""

from .definitions import SETTINGS, by_group, by_owner, by_table, setting
from .schema import GROUPS, Setting, validate

__all__ = ["GROUPS", "SETTINGS", "Setting", "by_group", "by_owner", "by_table", "setting", "validate"]
