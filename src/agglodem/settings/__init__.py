"""Every user setting defined once: `Setting` (schema.py), the list (definitions.py; the build's
own N, seed and surface energies in build.py), the API objects from named values (resolve.py),
config files (config_file.py), and docs/options.md (docs.py:
`python -m agglodem.settings.docs > docs/options.md`)."""

from .definitions import SETTINGS, by_group, by_owner, by_table, setting
from .schema import GROUPS, Setting, validate

__all__ = ["GROUPS", "SETTINGS", "Setting", "by_group", "by_owner", "by_table", "setting", "validate"]
