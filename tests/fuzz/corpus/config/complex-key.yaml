components:
  - name: r
    plugin: sim
    kind: hardware
    params:
      ? seed: 2
        x: 1
