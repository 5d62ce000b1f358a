"""The kiosk's page templates, CSS and JS and the check page, kept at the top level for
operators to read and ship in the wheel as the package ``g2g_templates``. A venue overrides
any of them with a file of the same name in ``venues/<name>/templates/``, or themes the page
with ``[theme]`` in its venue.toml."""
