name: procthor_4rooms
generator:
  style: procthor
  rooms: '4'
splits:
  test:
  - generate:
      seed: 7007
      count: 8
