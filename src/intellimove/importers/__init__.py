"""Importers: file formats (office/school XML floor plans, R2V wall plans, Matterport3D
``.house`` files, Spark-DSG scene graphs) turned into the layers of a semantic map.

Every importer returns an :class:`~intellimove.importers.result.ImportResult` (the layers
without graph edges, the source, the format, warnings and the format's report);
:func:`intellimove.importers.registry.import_any` picks the importer by a file's content.
"""
