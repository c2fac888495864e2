"""Pictures, tables, plots and pages as pure functions: image grids and strips, text and HTML tables, SVG axes. Above core only (colour maps, sRGB); no file is read or written here."""
