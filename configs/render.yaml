# Preview rendering: haar_render and the previews other tools write. Every key: docs/config.md#render
render:
  view: three_quarter          # front, back, left, right, three_quarter, top
  width: 1024                  # pixels (a contact sheet uses this per cell)
  height: 1024
  hair_color: [0.35, 0.22, 0.12]   # sRGB in [0, 1]
  skin_color: [0.80, 0.63, 0.53]
  line_width: 1.2              # strand width in pixels
  hair_opacity: 0.85
  draw_head: true
  margin: 0.04                 # free border, fraction of the smaller image side
  max_strands: 0               # 0 = draw every strand; else an evenly spread subset of this many
  sheet_columns: 0             # contact sheets: 0 = as near square as the count allows
head:
  obj: ""                      # OBJ with a `scalp` group; "" = data/head/default_head.obj
  scalp_resolution: 256
  cache_dir: ""                # scalp-map cache; "" = ~/.cache/haar
