"""
Fleet studies: a table of bridges times a grid of damper designs and temperatures, run on Dask.

``inventory`` reads and checks the study (one reason per bad row), ``cases`` computes one case
(a first-mode envelope with its Eurocode verdicts), ``runner`` runs the cases on a Dask cluster
and writes them to a Parquet dataset partitioned by bridge, ``report`` summarises a dataset
(matplotlib is imported there only).
"""
