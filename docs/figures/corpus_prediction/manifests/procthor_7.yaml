name: procthor_7rooms
generator:
  style: procthor
  rooms: '7'
splits:
  test:
  - generate:
      seed: 7007
      count: 8
