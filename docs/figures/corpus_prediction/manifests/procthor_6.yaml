name: procthor_6rooms
generator:
  style: procthor
  rooms: '6'
splits:
  test:
  - generate:
      seed: 7007
      count: 8
