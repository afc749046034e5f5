"""robconf's command line (installed as ``robconf_cli``): wiring only, no computation."""
