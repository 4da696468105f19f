name: home_3rooms
generator:
  style: home
  rooms: '3'
splits:
  test:
  - generate:
      seed: 7007
      count: 4
