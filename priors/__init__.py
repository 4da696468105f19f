"""Priors shipped with objsearch (installed as the package ``objsearch_priors``); see MANIFEST.md."""
