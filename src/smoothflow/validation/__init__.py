"""Validation against references nobody here wrote: analytic solutions
(:mod:`.analytic`) and published experiments (:mod:`smoothflow.reference`),
run case by case by :mod:`.suite` (``smoothflow validate``)."""
