from django.contrib import admin
from django.urls import path

from . import console, dashboard, views

urlpatterns = [
    path("s/<slug:slug>/", views.entry, name="entry"),
    path("p/<str:token>/", views.participant, name="participant"),
    path("p/<str:token>/instructions", views.instructions_done, name="instructions_done"),
    path("p/<str:token>/soundcheck.wav", views.soundcheck_audio, name="soundcheck_audio"),
    path("p/<str:token>/soundcheck", views.soundcheck_answer, name="soundcheck_answer"),
    path("p/<str:token>/block", views.block_done, name="block_done"),
    path("p/<str:token>/undo-decline", views.undo_decline, name="undo_decline"),
    path("p/<str:token>/trial/<int:index>/start", views.trial_start, name="trial_start"),
    path("p/<str:token>/trial/<int:index>/events", views.trial_events, name="trial_events"),
    path("p/<str:token>/trial/<int:index>/answer", views.trial_answer, name="trial_answer"),
    path("p/<str:token>/submitted", views.submitted, name="submitted"),
    path("m/<str:media_token>/<str:name>", views.trial_media, name="trial_media"),
    path("healthz", views.healthz, name="healthz"),
    path("favicon.ico", views.favicon, name="favicon"),
    path("dashboard/", dashboard.index, name="dashboard"),
    path("dashboard/<slug:slug>/", dashboard.study, name="dashboard_study"),
    path("dashboard/<slug:slug>/preview", console.preview, name="console_preview"),
    path("dashboard/<slug:slug>/state", console.state, name="console_state"),
    path("dashboard/<slug:slug>/target", console.target, name="console_target"),
    path("dashboard/<slug:slug>/test-run", console.test_run, name="console_test_run"),
    path("dashboard/<slug:slug>/live.json", console.live, name="console_live"),
    path("dashboard/<slug:slug>/gallery/", dashboard.gallery, name="gallery"),
    path("dashboard/<slug:slug>/stimulus/<int:pk>/<str:name>", dashboard.stimulus_media, name="stimulus_media"),
    path("dashboard/<slug:slug>/<str:kind>.csv", dashboard.download, name="download"),
    path("dashboard/<slug:slug>/study.json", dashboard.download_study_settings, name="download_study_settings"),
    path("admin/", admin.site.urls),
]
