"""The Streamlit side of the dashboard, one small module per concern (Streamlit is allowed here, in ``app.py`` and
in ``pages/``, never in the ``nnfb`` library):

* ``keys`` — the ``st.session_state`` keys; ``config`` — sample data, choices and defaults, environment;
* ``state`` — reading and changing the shared settings; ``cache`` — every ``st.cache_*`` wrapper;
* ``model_source`` — which model the run uses and how the command line gets it again; ``context`` — the run's
  :class:`~ui.context.AppContext`, built once, its warnings carried as data;
* ``frame`` — what surrounds every page (menu, sidebar, warnings) and how a page gets its context, deep links
  included; ``nav`` — the pages and their menu; ``sidebar`` — the shared settings;
* ``uploads`` — the training and session uploads (one path each); ``library`` — the session library's side of
  the Sessions and Progress pages (``library_models``: its stored models and training tables);
* ``widgets`` — display frames and small helpers several pages use (user strings as text); ``advice`` — NNFB's
  advice on screen (outcome box, drivers, alternatives, the ranges and the band the charts shade); ``bounds``,
  ``whatif``, ``live`` — the larger pieces of the Tuning, Stroke and Live pages.
"""
