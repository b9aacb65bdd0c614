format: ndtkit-map-tiles
version: 2
type: ndt
cell_size_m: 1
tile_size_m: 2
frame: map
label_space: unstated
cells: 16
tiles:
  - {x: 0, y: 0, cells: 4, file: tile_0_0.ndtmap, crc32: 3421840377}
  - {x: 0, y: 1, cells: 4, file: tile_0_1.ndtmap, crc32: 646157472}
  - {x: 1, y: 0, cells: 4, file: tile_1_0.ndtmap, crc32: 236752300}
  - {x: 1, y: 1, cells: 4, file: tile_1_1.ndtmap, crc32: 2165041822}
# crc32: 6053663b
