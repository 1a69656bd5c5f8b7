"""A plugin with a bug: importing it fails."""

import a_module_that_is_not_installed  # noqa: F401

FAMILY = None
