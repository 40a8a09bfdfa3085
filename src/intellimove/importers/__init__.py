"""Importers: file formats (office/school XML floor plans, R2V wall plans, Spark-DSG scene
graphs) turned into the layers of a semantic map.

Every importer returns an :class:`~intellimove.importers.result.ImportResult`: the layers
without graph edges, the source, the format, warnings and the format's report.
"""
