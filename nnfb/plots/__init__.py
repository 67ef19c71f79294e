"""Plotly figure builders: pure functions from data to ``go.Figure``, shared by the dashboard and the report.

``nnfb.plots.session``: a session's expert-probability timeline, its features against expert ranges, one stroke
against the training distributions. ``nnfb.plots.evaluation``: the paper's Figure 3 (λ curve) and Figure 4
(effectiveness against time-cost). ``nnfb.plots.style``: what every figure shares (colours, user text escaped for
Plotly, a grid of panels).
"""
