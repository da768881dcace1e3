# Cross-module scenarios and end-to-end checks (added as the modules that they join land).
