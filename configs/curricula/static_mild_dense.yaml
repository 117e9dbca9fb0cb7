# Obstacles from none to dense, each stage passed when the success rate over the last 100
# training episodes of the stage reaches 0.6.
curriculum:
  stages:
    - name: static
      env: {nav: {obstacles: {preset: static}}}
      until: {success_rate: 0.6, window: 100}
    - name: mild
      env: {nav: {obstacles: {preset: mild}}}
      until: {success_rate: 0.6, window: 100}
    - name: dense
      env: {nav: {obstacles: {preset: dense}}}
