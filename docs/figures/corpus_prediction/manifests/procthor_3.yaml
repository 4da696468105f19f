name: procthor_3rooms
generator:
  style: procthor
  rooms: '3'
splits:
  test:
  - generate:
      seed: 7007
      count: 8
