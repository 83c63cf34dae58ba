# The camerino by day on 15 June 1572 (Julian) at four hours, against the overcast sky.
#   .venv/bin/lightsim study studies/camerino_day.yaml --out out/study_day
scene: ../scenes/camerino.usda
axes:
  lighting: [day, day_overcast]
  camera: [/Camerino/Cameras/Room]
  date: [1572-06-15]
  hour: ["08:00", "10:00", "12:00", "16:00"]
baseline: {lighting: day}
render: {quality: preview, resolution: 360x240}
