"""The raster-size limit every importer that sizes its grid from the data checks."""

#: Largest grid (cells) an importer allocates. A dwelling at 0.05 m needs well under 1 M cells
#: and the largest shared office floor about 3 M; more means a wrong scale, an outlier
#: coordinate or a tiny resolution, refused before the grid is allocated.
MAX_CELLS = 25_000_000
