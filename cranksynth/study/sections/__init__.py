"""The sections of a study: one module per section of :data:`cranksynth.study.runner.SECTIONS`.

A section is a function ``section_<name>(run)`` of a
:class:`~cranksynth.study.sections.common.StudyRun` that fills ``run.data[name]`` (JSON-ready)
and the objects the figures draw (``run.objects``).  The modules are ``design``, ``response``,
``pd_branches``, ``operating``, ``instability``, ``tongue``, ``superharmonic``, ``harmonics``,
``modal``, ``distributed``, ``dissertation``, ``mms``, ``optimization`` (with a design
problem's ``optimum``), ``comparison`` and ``verdict``; what several of them share (the
:class:`StudyRun`, its progress bar, the operating speed, the SI rod, the centred study's
ranges) is in ``common``.  The order, the data the sections pass on to each other through
``run.objects`` and what runs for which study are the runner's (:mod:`cranksynth.study.runner`).
This package imports nothing: a section is imported by its module's path.
"""
