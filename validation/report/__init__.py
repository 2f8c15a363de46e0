"""What a study's reader sees: table layout (``layout.py``), its Markdown and LaTeX renderers, the
report and its outputs (``outputs.py``), the design family's report (``family.py``) and the figures."""
