"""The thesis studies run end to end on the offline engine (``mrs study NAME``), one module per study, and
their shared sweep / operating-point / report toolkit (:mod:`mr_studies.common`)."""
