# docker compose up: the twin on http://127.0.0.1:8000, its data and recordings in volumes.
services:
  uuvtwin:
    build: .
    image: uuvtwin:latest
    ports:
      - "127.0.0.1:8000:8000"
    volumes:
      - data:/data
      - recordings:/recordings
    restart: unless-stopped
    healthcheck:
      test: ["CMD", "python", "-c", "import urllib.request; urllib.request.urlopen('http://127.0.0.1:8000/api/health')"]
      interval: 30s
      timeout: 5s
      retries: 3

volumes:
  data:
  recordings:
