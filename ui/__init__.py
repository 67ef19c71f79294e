"""Streamlit side of the dashboard: shared state (``ui.state``) and small rendering helpers (``ui.widgets``).

Streamlit is allowed here and in ``app.py``/``pages/``, never in the ``nnfb`` library.
"""
