"""objsearch's command line (installed as ``objsearch_cli``): thin click commands over the library."""
