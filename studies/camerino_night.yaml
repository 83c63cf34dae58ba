# Candles, torches and oil lamps in the camerino, from the room and from the visitor's place,
# with the beeswax candles swapped for tallow ones, and the flames' flicker over two seconds.
#   .venv/bin/lightsim study studies/camerino_night.yaml --out out/study
scene: ../scenes/camerino.usda
axes:
  lighting: [night_candles, night_torches, night_oil_lamps]
  camera: [/Camerino/Cameras/Room, /Camerino/Cameras/Visitor]
  source:
    - {}
    - {candle/beeswax: candle/tallow}
  time: {duration: 2s, fps: 12}
baseline: {lighting: night_candles}
render: {resolution: 360x240, noise: 5%, time_budget: 60s}
